"""Networks from files in a navigator: ``apply_behaviour_params`` (what ``run``, ``bench`` and,
later, ``serve`` use), ``with_behaviour_params``, and ``--behaviour-params`` changing what
``nfnav run`` and ``nfnav bench`` drive."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli.main import main
from core.fuzzy import load_network, save_network
from core.nav.bbfh import BBFHNavigator
from core.nav.behaviour_params import (
    apply_behaviour_params,
    parse_behaviour_params,
    with_behaviour_params,
)
from core.nav.behaviours import OBSTACLE_AVOIDANCE
from core.nav.params import load_bbfh_params
from core.nav.registry import make_navigator
from core.nav.sectors import ZERO_FORCES
from core.plan.factory import make_controller
from core.record import channels as ch
from core.record import read_recording
from core.robots import load_robot

HAND = load_bbfh_params().behaviour_files


def _scaled(name: str, factor: float, path: Path) -> Path:
    """The hand-tuned ``name`` network with every consequent times ``factor``."""
    net = load_network(HAND[name])
    save_network(net.with_parameters(net.premise_vector(), factor * net.consequent_vector()), path)
    return path


@pytest.mark.parametrize("planner", ["none", "map"])
def test_the_loaded_network_is_the_one_in_use(planner: str, tmp_path: Path) -> None:
    robot = load_robot("p3at")
    nav = make_controller("bbfh", robot, planner)
    path = _scaled("wall_following_left", 0.5, tmp_path / "wf.json")
    used = apply_behaviour_params(nav, {"wall_following_left": path})
    assert used == {"wall_following_left": str(path)}
    local = getattr(nav, "inner", nav)
    assert isinstance(local, BBFHNavigator)
    assert local.behaviours.wall_following_left == load_network(path)
    assert local.behaviours.sources["wall_following_left"] == str(path)
    assert local.params.behaviour_files["wall_following_left"] == path
    # ... and the behaviour's output is the new network's.
    out = local.behaviours.follow_wall(ZERO_FORCES, left=True)
    (hand_turn,) = load_network(HAND["wall_following_left"]).evaluate_one((0.0, 0.0))
    assert out.turn_deg == pytest.approx(0.5 * hand_turn)


def test_a_file_that_does_not_fit_changes_nothing(tmp_path: Path) -> None:
    nav = BBFHNavigator(load_robot("car"))
    before = nav.behaviours.goal_seeking
    good = _scaled("goal_seeking", 2.0, tmp_path / "gs.json")
    with pytest.raises(ValueError, match=r"wall_following_left needs inputs \['side_force'"):
        apply_behaviour_params(nav, {"goal_seeking": good, "wall_following_left": good})
    assert nav.behaviours.goal_seeking is before  # all or nothing
    with pytest.raises(ValueError, match="has no behaviour networks"):
        apply_behaviour_params(make_navigator("vfh", load_robot("car")), {"goal_seeking": good})
    with pytest.raises(ValueError, match="needs inputs"):
        with_behaviour_params(load_bbfh_params(), {"obstacle_avoidance": good})
    params = with_behaviour_params(load_bbfh_params(), {"goal_seeking": good})
    assert params.behaviour_files["goal_seeking"] == good
    assert BBFHNavigator(load_robot("car"), params).behaviours.goal_seeking == load_network(good)


def test_an_arbiter_from_a_file_decides(tmp_path: Path) -> None:
    arbiter = load_network(HAND["arbiter"])
    always_avoid = arbiter.with_parameters(
        arbiter.premise_vector(), 0.0 * arbiter.consequent_vector()
    )
    path = tmp_path / "arbiter.json"
    save_network(always_avoid, path)
    nav = BBFHNavigator(load_robot("car"))
    assert nav.behaviours.arbitrate(ZERO_FORCES, 0.0, "argmax")[0] != OBSTACLE_AVOIDANCE
    apply_behaviour_params(nav, {"arbiter": path})
    assert nav.behaviours.arbitrate(ZERO_FORCES, 0.0, "argmax")[0] == OBSTACLE_AVOIDANCE


def test_parse_behaviour_params(tmp_path: Path) -> None:
    f = tmp_path / "n.json"
    f.write_text("{}")
    assert parse_behaviour_params([f"goal_seeking={f}"]) == {"goal_seeking": f}
    with pytest.raises(ValueError, match="given twice"):
        parse_behaviour_params([f"goal_seeking={f}", f"goal_seeking={f}"])


def _steering(path: Path) -> list[float]:
    return [
        float(m["steering_rad"]) for _, m in read_recording(path).get(ch.CMD)
        if m["steering_rad"] is not None and not m["is_stop"]
    ]  # fmt: skip


def test_behaviour_params_change_what_run_drives(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A goal-seeking network that never steers: as the low-level controller of every
    # behaviour, the car then drives straight whatever the behaviours ask.
    straight = _scaled("goal_seeking", 0.0, tmp_path / "straight.json")
    common = ["run", "--map", "cluttered", "--start", "-7.5,-7.5,-45", "--planner", "none",
              "--max-time", "6", "--json"]  # fmt: skip
    plain, learned = tmp_path / "plain.mcap", tmp_path / "straight.mcap"
    main([*common, "--record", str(plain)])
    capsys.readouterr()
    main([*common, "--record", str(learned), "--behaviour-params", f"goal_seeking={straight}"])
    doc = json.loads(capsys.readouterr().out)
    assert doc["behaviour_params"] == {"goal_seeking": str(straight)}
    assert read_recording(learned).meta["behaviour_params"] == {"goal_seeking": str(straight)}
    assert max(abs(s) for s in _steering(plain)) > 0.1
    assert max(abs(s) for s in _steering(learned)) == 0.0
    code = main(["run", "--controller", "vfh", "--max-time", "1",
                 "--behaviour-params", f"goal_seeking={straight}"])  # fmt: skip
    assert code == 2 and "has no behaviour networks" in capsys.readouterr().err


def test_behaviour_params_reach_the_bench_workers(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from core.bench.runner import default_maps_dir

    straight = _scaled("goal_seeking", 0.0, tmp_path / "straight.json")
    args = ["bench", "--maps", str(default_maps_dir() / "parallel_walls.json"), "--robots",
            "car", "--planners", "none", "--max-time", "4", "--workers", "2", "--json"]  # fmt: skip
    assert main(args) == 0
    plain = json.loads(capsys.readouterr().out)["runs"]
    assert main([*args, "--behaviour-params", f"goal_seeking={straight}"]) == 0
    runs = json.loads(capsys.readouterr().out)["runs"]
    assert len(runs) == len(plain) == 2
    assert all(r["steer_variation_rad"] == 0.0 for r in runs)
    assert any(r["steer_variation_rad"] > 0.0 for r in plain)
    bad = ["bench", "--maps", str(default_maps_dir() / "parallel_walls.json"), "--controllers",
           "vfh", "--behaviour-params", f"goal_seeking={straight}"]  # fmt: skip
    assert main(bad) == 2 and "has no behaviour networks" in capsys.readouterr().err
