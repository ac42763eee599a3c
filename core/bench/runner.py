"""Benchmark sweeps: every scenario of every map x robots x noise models x seeds.

Jobs are plain picklable tuples so a process pool (or a Ray cluster, :func:`run_jobs` with
``ray_address``) can run them; results come back in job order, and each episode depends only
on its job, so a sweep is reproducible whatever the number of workers or where it ran.

A job may carry its episode protocol (``config``, e.g. BARN's), network files in place of
the hand-tuned behaviour networks (``behaviour_params``, ``(name, file)`` pairs:
:func:`core.nav.behaviour_params.apply_behaviour_params`), the reference path length
for SPL (``reference_m``, from :func:`attach_references`: A* on the map, once per map, start,
goal and robot) and BARN's optimal time (``optimal_time_s``) for the BARN score.
The minimum clearance is sampled every ``clearance_every`` steps (5 by default: every step
adds about 60 % to a sweep's time; contacts are always sampled).
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from importlib import resources
from itertools import product
from pathlib import Path
from typing import cast

from core.bench.barn import BARN_PROTOCOL, BarnWorld, barn_score
from core.bench.episode import EpisodeConfig, EpisodeResult, run_episode
from core.maps import Goal, Map, StartPose
from core.nav.astar import reference_path
from core.plan.factory import make_controller
from core.robots import load_robot
from core.sim import SimConfig, parse_noise
from core.sim.config import SensorSet


@dataclass(frozen=True, slots=True)
class Job:
    world_map: Map
    start: StartPose
    goal: Goal
    robot: str
    controller: str
    noise: str
    seed: int
    max_time_s: float
    config: EpisodeConfig | None = None
    reference_m: float | None = None
    optimal_time_s: float | None = None
    clearance_every: int = 5
    planner: str = "none"
    sensors: str = "sonar"
    behaviour_params: tuple[tuple[str, str], ...] = ()


def make_jobs(
    maps: Sequence[Map],
    robots: Sequence[str],
    controllers: Sequence[str],
    noises: Sequence[str],
    seeds: int,
    max_time_s: float,
    planners: Sequence[str] = ("none",),
) -> list[Job]:
    return [
        Job(m, start, goal, robot, controller, noise, seed, max_time_s, planner=planner)
        for m in maps
        for start, goal in m.scenario_pairs()
        for robot, controller, planner, noise, seed in product(
            robots, controllers, planners, noises, range(seeds)
        )
    ]


def make_barn_jobs(
    worlds: Sequence[BarnWorld],
    robots: Sequence[str],
    controllers: Sequence[str],
    noises: Sequence[str],
    seeds: int,
    planners: Sequence[str] = ("none",),
) -> list[Job]:
    """BARN's protocol on every world: 100 s, success within 1 m, the first contact ends it."""
    return [
        Job(
            w.world_map,
            w.world_map.starts[0],
            w.world_map.goals[0],
            robot,
            controller,
            noise,
            seed,
            BARN_PROTOCOL.max_time_s,
            config=BARN_PROTOCOL,
            optimal_time_s=w.optimal_time_s,
            planner=planner,
        )
        for w in worlds
        for robot, controller, planner, noise, seed in product(
            robots, controllers, planners, noises, range(seeds)
        )
    ]


def attach_references(jobs: Sequence[Job]) -> list[Job]:
    """The jobs with ``reference_m`` set: the A* reference path length on each job's map.

    Planned once per (map, start, goal, robot) and shared by every job on it; ``None`` when
    the goal cannot be reached by the robot's inscribed disc.
    """
    cache: dict[tuple[int, str, float, float, float, float], float | None] = {}
    out: list[Job] = []
    for job in jobs:
        key = (
            id(job.world_map),
            job.robot,
            job.start.x_m,
            job.start.y_m,
            job.goal.x_m,
            job.goal.y_m,
        )
        if key not in cache:
            planned = reference_path(
                job.world_map,
                load_robot(job.robot),
                (job.start.x_m, job.start.y_m),
                (job.goal.x_m, job.goal.y_m),
            )
            cache[key] = None if planned is None else planned.length_m
        out.append(replace(job, reference_m=cache[key]))
    return out


def run_job(job: Job) -> EpisodeResult:
    robot = load_robot(job.robot)
    nav = make_controller(job.controller, robot, job.planner)
    if job.behaviour_params:
        from core.nav.behaviour_params import apply_behaviour_params

        apply_behaviour_params(nav, dict(job.behaviour_params))
    sim_cfg = SimConfig(
        noise=parse_noise(job.noise), seed=job.seed, sensors=cast(SensorSet, job.sensors)
    )
    res = run_episode(
        job.world_map,
        robot,
        job.start,
        job.goal,
        nav,
        sim_cfg,
        replace(
            job.config or EpisodeConfig(max_time_s=job.max_time_s),
            clearance_every=job.clearance_every,
        ),
        noise_label=job.noise,
    ).with_reference(job.reference_m)
    res = replace(res, sensors=job.sensors)
    if job.optimal_time_s is not None:
        res = replace(res, barn_score=barn_score(res.success, res.time_s, job.optimal_time_s))
    return res


def run_jobs(
    jobs: Sequence[Job],
    workers: int = 1,
    progress: Callable[[EpisodeResult], None] | None = None,
    ray_address: str | None = None,
) -> list[EpisodeResult]:
    """Run every job, in job order; on ``workers`` processes, or as Ray tasks.

    ``ray_address``: ``"auto"`` joins the local cluster or starts one with ``workers`` CPUs;
    any other value is a cluster address for ``ray.init``.
    """
    if ray_address is not None:
        from core.bench.ray_backend import run_jobs_ray

        return run_jobs_ray(jobs, run_job, ray_address, max(1, workers), progress)
    results: list[EpisodeResult] = []
    if workers <= 1:
        for job in jobs:
            res = run_job(job)
            results.append(res)
            if progress:
                progress(res)
        return results
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for res in pool.map(run_job, jobs, chunksize=1):
            results.append(res)
            if progress:
                progress(res)
    return results


def summarise(results: Iterable[EpisodeResult]) -> dict[str, object]:
    """Per controller (``bbfh``, or ``bbfh+map`` under a planner): rates and means."""
    groups: dict[str, list[EpisodeResult]] = {}
    for r in results:
        groups.setdefault(r.label, []).append(r)
    out: dict[str, object] = {}
    for name, rs in sorted(groups.items()):
        ok = [r for r in rs if r.success]
        out[name] = {
            "runs": len(rs),
            "success_rate": round(len(ok) / len(rs), 4),
            "collision_rate": round(sum(1 for r in rs if r.collisions > 0) / len(rs), 4),
            "collisions": sum(r.collisions for r in rs),
            "mean_time_s": _mean([r.time_s for r in ok]),
            "mean_path_length_m": _mean([r.path_length_m for r in ok]),
            "steer_variation_rad": _mean([r.steer_variation_rad for r in rs]),
            "control_power": _mean([r.control_power for r in rs]),
            "step_time_us_median": _mean([r.step_time_us["median"] for r in rs]),
            "escapes": sum(r.escapes for r in rs),
            "timeout_rate": round(
                sum(1 for r in rs if not r.success and r.collisions == 0) / len(rs), 4
            ),
            "spl": _mean([r.spl for r in rs if r.spl is not None]),
            "min_clearance_m": _min([r.min_clearance_m for r in rs]),
            "mean_min_clearance_m": _mean(
                [r.min_clearance_m for r in rs if math.isfinite(r.min_clearance_m)]
            ),
        }
        scores = [r.barn_score for r in rs if r.barn_score is not None]
        if scores:
            entry = out[name]
            assert isinstance(entry, dict)
            entry["barn_score"] = _mean(scores)
    return out


def _min(values: list[float]) -> float | None:
    finite = [v for v in values if math.isfinite(v)]
    return round(min(finite), 4) if finite else None


def _mean(values: list[float]) -> float | None:
    return round(statistics.fmean(values), 4) if values else None


def profile(
    world_map: Map,
    start: StartPose,
    goal: Goal,
    robot_name: str = "p3at",
    repeats: int = 3,
    planner: str = "none",
) -> dict[str, object]:
    """Navigator step time (under ``planner``: planning included, re-plans amortised over
    the steps) and the closed loop's real-time factor on one scenario."""
    robot = load_robot(robot_name)
    step_medians, step_p99s, factors = [], [], []
    for seed in range(repeats):
        nav = make_controller("bbfh", robot, planner)
        t0 = time.perf_counter()
        # The loop alone: no clearance probe (a metric, not part of the control cycle).
        res = run_episode(
            world_map,
            robot,
            start,
            goal,
            nav,
            SimConfig(seed=seed),
            EpisodeConfig(clearance_every=0),
        )
        wall = time.perf_counter() - t0
        step_medians.append(res.step_time_us["median"])
        step_p99s.append(res.step_time_us["p99"])
        factors.append(res.time_s / wall if wall > 0 else math.inf)
    return {
        "map": world_map.name,
        "robot": robot_name,
        "step_time_us": {
            "median": round(statistics.median(step_medians), 1),
            "p99": round(statistics.median(step_p99s), 1),
        },
        "real_time_factor": round(statistics.median(factors), 1),
        "repeats": repeats,
        "planner": planner,
    }


def default_maps_dir() -> Path:
    """The built-in worlds: package data of :mod:`core.maps` (``maps/`` in a checkout is a
    link to the same folder), so an installed wheel finds them from any folder."""
    return Path(str(resources.files("core.maps") / "builtin"))


def with_sensors(jobs: Sequence[Job], sensors: Sequence[str]) -> list[Job]:
    """Every job once per sensor set (a sweep dimension), in order."""
    return [replace(j, sensors=sen) for j in jobs for sen in sensors]
