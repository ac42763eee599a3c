"""Benchmark sweeps: every scenario of every map x robots x noise models x seeds.

Jobs are plain picklable tuples so a process pool can run them; results come back in
job order, so a sweep is reproducible whatever the number of workers.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from core.bench.episode import EpisodeConfig, EpisodeResult, run_episode
from core.maps import Goal, Map, StartPose
from core.nav.registry import make_navigator
from core.robots import load_robot
from core.sim import SimConfig, parse_noise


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


def make_jobs(
    maps: Sequence[Map],
    robots: Sequence[str],
    controllers: Sequence[str],
    noises: Sequence[str],
    seeds: int,
    max_time_s: float,
) -> list[Job]:
    jobs = []
    for m in maps:
        for start, goal in m.scenario_pairs():
            for robot in robots:
                for controller in controllers:
                    for noise in noises:
                        for seed in range(seeds):
                            jobs.append(
                                Job(m, start, goal, robot, controller, noise, seed, max_time_s)
                            )
    return jobs


def run_job(job: Job) -> EpisodeResult:
    robot = load_robot(job.robot)
    nav = make_navigator(job.controller, robot)
    sim_cfg = SimConfig(noise=parse_noise(job.noise), seed=job.seed)
    return run_episode(
        job.world_map,
        robot,
        job.start,
        job.goal,
        nav,
        sim_cfg,
        EpisodeConfig(max_time_s=job.max_time_s),
        noise_label=job.noise,
    )


def run_jobs(
    jobs: Sequence[Job],
    workers: int = 1,
    progress: Callable[[EpisodeResult], None] | None = None,
) -> list[EpisodeResult]:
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
    """Per controller (and overall): rates and means over the runs."""
    groups: dict[str, list[EpisodeResult]] = {}
    for r in results:
        groups.setdefault(r.controller, []).append(r)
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
        }
    return out


def _mean(values: list[float]) -> float | None:
    return round(statistics.fmean(values), 4) if values else None


def profile(
    world_map: Map, start: StartPose, goal: Goal, robot_name: str = "p3at", repeats: int = 3
) -> dict[str, object]:
    """Navigator step time and the closed loop's real-time factor on one scenario."""
    robot = load_robot(robot_name)
    step_medians, step_p99s, factors = [], [], []
    for seed in range(repeats):
        nav = make_navigator("bbfh", robot)
        t0 = time.perf_counter()
        res = run_episode(world_map, robot, start, goal, nav, SimConfig(seed=seed))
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
    }


def default_maps_dir() -> Path:
    return Path(__file__).resolve().parents[2] / "maps"
