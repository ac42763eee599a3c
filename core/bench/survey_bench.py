"""The WiFi survey benchmark: fit errors from a simulated drive, and the heat map's time.

``python -m core.bench.survey_bench [--map autolab16] [--duration-s 120] [--seed 0]
[--wall-loss-db 0] [--json]`` drives the P3-AT in the simulator for ``duration_s`` of
simulated time (the BBFH controller under the map planner, round a tour of the free
points nearest each access point), samples the simulator's RSSI model (:mod:`core.sim.sensors`) at
its own rate along the true path, fits every access point (:func:`core.loc.survey.fit_survey`)
and prints each fit's error against the planted values. It then times the bound heat map
and the one-more-AP suggestion (:mod:`core.loc.coverage`) on a 40 m x 18 m map with four
APs at 0.5 m cells (median of ``--repeats`` runs, wall clock).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import statistics
import sys
import time
from dataclasses import dataclass, replace

import numpy as np

from core.loc.coverage import bound_grid, suggest_access_point
from core.loc.survey import SurveyFit, SurveyParams, SurveySample, fit_survey
from core.maps.geometry import point_in_obstacle
from core.maps.model import AccessPoint, Bounds, Map
from core.nav.base import Navigator
from core.sim.sensors import RssiParams, SensorParams, motion_of, world_map_sensors

__all__ = ["DriveResult", "drive_survey", "fit_errors", "main", "time_heatmap"]


@dataclass(frozen=True, slots=True)
class DriveResult:
    samples: tuple[SurveySample, ...]
    duration_s: float
    goals_reached: int
    path_length_m: float


def _is_free(world_map: Map, x: float, y: float, clearance_m: float) -> bool:
    b = world_map.bounds
    if not (b.xmin_m + clearance_m <= x <= b.xmax_m - clearance_m):
        return False
    if not (b.ymin_m + clearance_m <= y <= b.ymax_m - clearance_m):
        return False
    offsets = [(0.0, 0.0)] + [
        (clearance_m * math.cos(a), clearance_m * math.sin(a))
        for a in np.linspace(0.0, 2.0 * math.pi, 8, endpoint=False)
    ]
    return not any(
        point_in_obstacle(x + dx, y + dy, o) for o in world_map.obstacles for dx, dy in offsets
    )


def _goal_near(
    world_map: Map, xy: tuple[float, float], clearance_m: float
) -> tuple[float, float] | None:
    """The free point nearest ``xy`` on rings of 0.25 m steps out to 6 m."""
    for radius in np.arange(0.0, 6.0, 0.25):
        count = max(1, int(2.0 * math.pi * radius / 0.25))
        for a in np.linspace(0.0, 2.0 * math.pi, count, endpoint=False):
            x, y = xy[0] + radius * math.cos(a), xy[1] + radius * math.sin(a)
            if _is_free(world_map, x, y, clearance_m):
                return float(x), float(y)
    return None


def tour_goals(
    world_map: Map, start_xy_m: tuple[float, float], clearance_m: float = 0.7
) -> list[tuple[float, float]]:
    """A survey tour: the free point nearest each access point, in the order that makes the
    shortest straight-line tour from ``start_xy_m`` (every order tried up to 7 APs, else
    nearest first), so the robot passes near every AP and far from the others."""
    goals = [
        g
        for a in world_map.access_points
        if (g := _goal_near(world_map, (a.x_m, a.y_m), clearance_m))
    ]
    if not goals:
        raise ValueError(f"map {world_map.name!r}: no reachable point near any access point")

    def length(order: tuple[tuple[float, float], ...]) -> float:
        pts = [start_xy_m, *order]
        return sum(math.dist(p, q) for p, q in itertools.pairwise(pts))

    if len(goals) <= 7:
        best: tuple[tuple[float, float], ...] = tuple(goals)
        for order in itertools.permutations(goals):
            if length(order) < length(best):
                best = order
        return list(best)
    tour, here, left = [], start_xy_m, list(goals)
    while left:
        nxt = min(left, key=lambda g: math.dist(here, g))
        left.remove(nxt)
        tour.append(nxt)
        here = nxt
    return tour


def drive_survey(
    world_map: Map,
    *,
    duration_s: float = 120.0,
    seed: int = 0,
    sensor_params: SensorParams | None = None,
    controller: str = "bbfh",
    goal_timeout_s: float = 40.0,
    near_m: float = 1.0,
    cruise_speed_mps: float | None = 0.6,
) -> DriveResult:
    """Drive the survey tour (:func:`tour_goals`, round and round; the next goal when the
    robot is within ``near_m`` of one, or after ``goal_timeout_s``) for ``duration_s``
    (simulated) and sample the RSSI of the map's access points along the true path.
    ``cruise_speed_mps``: a surveyor drives faster than the thesis's 0.3 m/s cruise (None
    keeps the robot's)."""
    from core.loop import ControlLoop
    from core.plan.factory import make_controller
    from core.robots import load_robot
    from core.sim import Simulator
    from core.types import Pose2D

    robot = load_robot(world_map.robot or "p3at")
    if cruise_speed_mps is not None:
        robot = replace(robot, cruise_speed_mps=min(cruise_speed_mps, robot.max_speed_mps))
    start = world_map.starts[0] if world_map.starts else None
    pose = Pose2D(start.x_m, start.y_m, start.heading_rad) if start else Pose2D(0.0, 0.0, 0.0)
    rng = np.random.default_rng(seed)
    sim = Simulator(world_map, robot, pose)
    navigator: Navigator = make_controller(controller, robot, planner="map")
    sensors = world_map_sensors(world_map, robot, sensor_params or SensorParams(), rng)
    goals = tour_goals(world_map, (pose.x_m, pose.y_m))
    goal = goals[0]
    navigator.reset(world_map)
    loop = ControlLoop(sim, navigator, goal, 0.1)
    samples: list[SurveySample] = []
    goal_since_s, reached, path_m = 0.0, 0, 0.0
    while sim.time_s < duration_s:
        before = sim.pose
        cyc = loop.cycle()
        p = sim.pose
        path_m += math.hypot(p.x_m - before.x_m, p.y_m - before.y_m)
        frame = sensors.poll(motion_of(sim))
        if frame.rssi is not None:
            for name, dbm in frame.rssi.dbm:
                samples.append(
                    SurveySample(frame.rssi.time_s, p.x_m, p.y_m, p.heading_rad, name, dbm)
                )
        near = math.hypot(p.x_m - goal[0], p.y_m - goal[1]) <= near_m
        if cyc.goal_reached or near or sim.time_s - goal_since_s > goal_timeout_s:
            reached += int(cyc.goal_reached or near)
            goal = goals[(goals.index(goal) + 1) % len(goals)]
            navigator.reset(world_map)
            loop.goal_xy_m = goal
            goal_since_s = sim.time_s
    return DriveResult(tuple(samples), sim.time_s, reached, path_m)


def fit_errors(
    fit: SurveyFit, truth: tuple[AccessPoint, ...], wall_loss_db: float
) -> list[dict[str, float | str]]:
    """Per AP: the fitted and planted P0, γ, σ and their differences."""
    planted = {a.name: a for a in truth}
    rows: list[dict[str, float | str]] = []
    for a in fit.aps:
        t = planted[a.name]
        rows.append(
            {
                "ap": a.name,
                "n": a.n_samples,
                "p0_dbm": a.p0_dbm,
                "p0_error_db": a.p0_dbm - t.p0_dbm,
                "gamma": a.gamma,
                "gamma_error": a.gamma - t.gamma,
                "sigma_db": a.sigma_db,
                "sigma_error_db": a.sigma_db - t.sigma_db,
                "p0_se_db": a.p0_se_db,
                "gamma_se": a.gamma_se,
                "wall_loss_error_db": (
                    math.nan if fit.wall_loss_db is None else fit.wall_loss_db - wall_loss_db
                ),
            }
        )
    return rows


def _hospital_aps() -> tuple[Bounds, tuple[AccessPoint, ...]]:
    bounds = Bounds(0.0, 0.0, 40.0, 18.0)
    aps = (
        AccessPoint("ap1", 5.0, 3.0, -30.0, 2.2, 4.0),
        AccessPoint("ap2", 20.0, 15.0, -30.0, 2.2, 4.0),
        AccessPoint("ap3", 35.0, 3.0, -30.0, 2.2, 4.0),
        AccessPoint("ap4", 12.0, 9.0, -30.0, 2.2, 4.0),
    )
    return bounds, aps


def time_heatmap(repeats: int = 5, params: SurveyParams | None = None) -> dict[str, float]:
    """Median wall time (s) of the heat map and of the suggestion on 40 m x 18 m."""
    p = params or SurveyParams()
    bounds, aps = _hospital_aps()
    heat, suggest = [], []
    grid = bound_grid(aps, bounds, p)
    s = suggest_access_point(aps, bounds, p)
    for _ in range(repeats):
        t0 = time.perf_counter()
        grid = bound_grid(aps, bounds, p)
        heat.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        s = suggest_access_point(aps, bounds, p)
        suggest.append(time.perf_counter() - t0)
    rows, cols = grid.shape
    return {
        "cells": float(rows * cols),
        "candidates": float(
            math.ceil(40.0 / p.candidate_cell_m) * math.ceil(18.0 / p.candidate_cell_m)
        ),
        "heatmap_s": statistics.median(heat),
        "suggest_s": statistics.median(suggest),
        "mean_bound_m": grid.mean_bound_m,
        "suggested_mean_bound_m": s.mean_bound_m,
    }


def main(argv: list[str] | None = None) -> int:
    from core.bench.runner import default_maps_dir
    from core.maps import load_map

    ap = argparse.ArgumentParser(prog="python -m core.bench.survey_bench", description=__doc__)
    ap.add_argument("--map", default="autolab16")
    ap.add_argument("--duration-s", type=float, default=120.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--wall-loss-db", type=float, default=0.0)
    ap.add_argument("--rssi-rate-hz", type=float, default=SurveyParams().rssi_rate_hz)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    path = default_maps_dir() / f"{args.map}.json"
    if not path.is_file():
        names = sorted(q.stem for q in default_maps_dir().glob("*.json"))
        ap.error(f"--map {args.map!r} is not a built-in world (built-in: {', '.join(names)})")
    world_map = load_map(path)
    sp = SensorParams(
        rssi=replace(RssiParams(), rate_hz=args.rssi_rate_hz, wall_attenuation_db=args.wall_loss_db)
    )
    t0 = time.perf_counter()
    drive = drive_survey(world_map, duration_s=args.duration_s, seed=args.seed, sensor_params=sp)
    drive_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    fit = fit_survey(drive.samples, world_map.access_points, world_map.obstacles)
    fit_s = time.perf_counter() - t0
    errors = fit_errors(fit, world_map.access_points, args.wall_loss_db)
    timing = time_heatmap(args.repeats)
    report = {
        "map": args.map,
        "duration_s": drive.duration_s,
        "samples": len(drive.samples),
        "goals_reached": drive.goals_reached,
        "path_length_m": drive.path_length_m,
        "drive_wall_s": drive_s,
        "fit_s": fit_s,
        "wall_loss_db": fit.wall_loss_db,
        "planted_wall_loss_db": args.wall_loss_db,
        "fits": errors,
        "heatmap": timing,
    }
    if args.json:
        json.dump(report, sys.stdout, indent=2)
        print()
        return 0
    print(
        f"survey on {args.map}: {drive.duration_s:.0f} s simulated, {len(drive.samples)} samples, "
        f"{drive.path_length_m:.1f} m driven, {drive.goals_reached} goals, fit {fit_s * 1e3:.1f} ms"
    )
    for r in errors:
        print(
            f"  {r['ap']}: n={r['n']} P0 {r['p0_dbm']:.2f} dBm (err {r['p0_error_db']:+.2f} dB)  "
            f"γ {r['gamma']:.3f} (err {r['gamma_error']:+.3f})  σ {r['sigma_db']:.2f} dB  "
            f"se P0 {r['p0_se_db']:.2f} γ {r['gamma_se']:.3f}"
        )
    if fit.wall_loss_db is not None:
        print(f"  wall loss {fit.wall_loss_db:.2f} dB (planted {args.wall_loss_db:g})")
    print(
        f"heat map 40 m x 18 m, {timing['cells']:.0f} cells: {timing['heatmap_s'] * 1e3:.1f} ms; "
        f"suggestion over {timing['candidates']:.0f} candidates: "
        f"{timing['suggest_s'] * 1e3:.0f} ms "
        f"(mean bound {timing['mean_bound_m']:.2f} -> {timing['suggested_mean_bound_m']:.2f} m)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
