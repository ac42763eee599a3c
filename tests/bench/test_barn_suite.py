"""BARN worlds, protocol and score; SPL and clearance metrics; the bench sweep's JSON."""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import replace
from pathlib import Path

import pytest

from cli.main import main
from core.bench.barn import BARN_PROTOCOL, barn_score, barn_table, load_barn
from core.bench.episode import EpisodeConfig, run_episode
from core.bench.runner import attach_references, make_barn_jobs, make_jobs, run_job, summarise
from core.datasets import data_dir
from core.maps import load_map
from core.nav.registry import make_navigator
from core.robots import load_robot
from core.sim import SimConfig

BARN_DIR = data_dir("barn")
MAPS_DIR = Path(__file__).resolve().parents[2] / "maps"


def test_barn_score_clips_time_between_two_and_eight_optimal_times():
    assert barn_score(False, 10.0, 5.0) == 0.0
    assert barn_score(True, 1.0, 5.0) == pytest.approx(0.5)  # faster than 2 OT counts as 2 OT
    assert barn_score(True, 20.0, 5.0) == pytest.approx(0.25)
    assert barn_score(True, 99.0, 5.0) == pytest.approx(1.0 / 8.0)


def test_barn_worlds_are_discs_with_the_protocol_start_and_goal():
    worlds = load_barn(BARN_DIR)
    assert len(worlds) == 25
    index_rows = (BARN_DIR / "index.csv").read_text().splitlines()[1:]
    counts = {int(r.split(",")[0]): int(r.split(",")[1]) for r in index_rows}
    for w in worlds:
        m = w.world_map
        assert len(m.obstacles) == counts[w.index]
        assert all(o.kind == "circle" and o.radius_m == pytest.approx(0.075) for o in m.obstacles)
        ((start, goal),) = m.scenario_pairs()
        assert (start.x_m, start.y_m, start.heading_rad) == (-2.25, 3.0, 1.57)
        assert (goal.x_m, goal.y_m) == (-2.25, 13.0)
        assert m.bounds.contains(goal.x_m, goal.y_m)
        assert 0.0 <= w.dwa_score <= 0.5 and w.optimal_time_s > 0


def test_barn_protocol_ends_within_one_metre_and_scores_the_run():
    world = load_barn(BARN_DIR, [36])[0]
    jobs = attach_references(make_barn_jobs([world], ["p3at"], ["crbc"], ["none"], 1))
    assert jobs[0].reference_m is not None and 9.5 < jobs[0].reference_m < 11.0
    res = run_job(jobs[0])
    assert res.success and res.collisions == 0
    # Ended as soon as the goal came within 1 m, well before the navigator's own stop.
    assert 0.9 < res.final_distance_m <= 1.0
    assert res.barn_score == pytest.approx(barn_score(True, res.time_s, world.optimal_time_s))
    assert res.spl == pytest.approx(
        jobs[0].reference_m / max(res.path_length_m, jobs[0].reference_m)
    )
    assert 0.0 < res.min_clearance_m < 2.0
    rows = barn_table([world], [res])
    assert rows[0]["world"] == 36 and rows[0]["success_rate"] == 1.0
    assert rows[0]["dwa_success"] == world.dwa_success
    assert summarise([res])["crbc"]["barn_score"] == pytest.approx(res.barn_score, abs=1e-4)


def test_end_on_collision_stops_at_the_first_contact():
    # VFH on the P3-AT touches a cylinder of BARN world 24 about 19 s in.
    m = load_barn(BARN_DIR, [24])[0].world_map
    robot = load_robot("p3at")
    start, goal = m.scenario_pairs()[0]
    runs = []
    for stop in (True, False):
        cfg = replace(BARN_PROTOCOL, end_on_collision=stop)
        nav = make_navigator("vfh", robot)
        runs.append(run_episode(m, robot, start, goal, nav, SimConfig(seed=0), cfg))
    stopped, carried_on = runs
    assert stopped.collisions == 1 and not stopped.success
    assert stopped.min_clearance_m < 0.02  # sampled at the contact itself
    assert carried_on.time_s > stopped.time_s + 1.0


def test_clearance_sampling_every_k_steps_never_reports_less_than_every_step():
    m = load_map(MAPS_DIR / "cluttered.json")
    robot = load_robot("p3at")
    start, goal = m.scenario_pairs()[0]
    out = []
    for every in (1, 10):
        cfg = EpisodeConfig(max_time_s=30.0, clearance_every=every)
        res = run_episode(
            m, robot, start, goal, make_navigator("bbfh", robot), SimConfig(seed=0), cfg
        )
        out.append(res)
    assert out[0].path_length_m == out[1].path_length_m  # sampling does not change the run
    assert 0.0 < out[0].min_clearance_m <= out[1].min_clearance_m
    assert json.dumps(out[0].to_json())  # finite clearance serialises


def test_spl_is_zero_on_failure_and_references_are_planned_once_per_scenario():
    m = load_map(MAPS_DIR / "cluttered.json")
    jobs = attach_references(make_jobs([m], ["p3at"], ["bbfh", "vfh"], ["none"], 2, 5.0))
    refs = {j.reference_m for j in jobs}
    assert len(refs) == len(m.scenario_pairs())  # one reference per scenario, shared
    res = run_job(jobs[0])  # 5 s is far too short to arrive
    assert not res.success and res.spl == 0.0
    assert res.to_json()["spl"] == 0.0 and "barn_score" not in res.to_json()


def test_cli_bench_on_barn_prints_the_summary_keys(tmp_path, capsys):
    sample = tmp_path / "barn"
    sample.mkdir()
    lines = (BARN_DIR / "index.csv").read_text().splitlines()
    (sample / "index.csv").write_text(
        "\n".join([lines[0], *[r for r in lines[1:] if r.split(",")[0] == "36"]]) + "\n"
    )
    shutil.copy(BARN_DIR / "world_36_cylinders.csv", sample)
    code = main(
        [
            "bench",
            "--worlds",
            f"barn:{sample}",
            "--controllers",
            "bbfh,crbc",
            "--seeds",
            "1",
            "--json",
        ]
    )
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    for key in (
        "success_rate",
        "collision_rate",
        "spl",
        "steer_variation_rad",
        "control_power",
        "step_time_us_median",
        "barn_score",
        "mean_time_s",
        "escapes",
    ):
        # BARN is an unknown-map benchmark: the planner defaults to the sensed grid.
        assert key in doc["summary"]["bbfh+grid"], key
    assert len(doc["runs"]) == 2 and {r["controller"] for r in doc["runs"]} == {"bbfh", "crbc"}
    assert {r["planner"] for r in doc["runs"]} == {"grid"}
    assert all("min_clearance_m" in r and "spl" in r and "barn_score" in r for r in doc["runs"])
    assert [row["world"] for row in doc["barn"]] == [36, 36]


def test_cli_bench_rejects_unknown_world_kinds(capsys):
    assert main(["bench", "--worlds", "gazebo:/nowhere"]) == 2
    assert "barn:DIR" in capsys.readouterr().err
    assert main(["bench", "--worlds", "barn:/nowhere/at/all"]) == 2


def test_summary_min_clearance_ignores_unsampled_runs():
    m = load_map(MAPS_DIR / "cluttered.json")
    job = make_jobs([m], ["p3at"], ["crbc"], ["none"], 1, 3.0)[0]
    res = run_job(replace(job, config=EpisodeConfig(max_time_s=3.0)))
    s = summarise([res, replace(res, min_clearance_m=math.inf)])["crbc"]
    assert s["min_clearance_m"] == pytest.approx(round(res.min_clearance_m, 4))
