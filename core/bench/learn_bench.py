"""Learning benchmark: behaviours learned from a scripted expert's demonstrations against
the hand-tuned ones, on the built-in worlds, in the same runs.

    python -m core.bench.learn_bench [--behaviour wall_following_left] [--method hybrid]
                                     [--demo-s 60] [--robots car,p3at] [--noise none]
                                     [--workers 2] [--seed 0] [--out DIR] [--json]
    nfnav bench-learn ...            (the same)

1. **Demonstrations.** The scripted expert (:mod:`core.learn.expert`) drives the behaviour
   from the simulator's true map on the demonstration scenarios (:data:`DEMO_SCENARIOS`:
   starts beside walls in four built-in worlds, ``--demo-s`` seconds each, alternating the
   robots), recorded to MCAP files exactly as ``nfnav run --record FILE --demo-for NAME
   --expert`` records them. Five minutes at most in all (the target).
2. **Training.** :func:`core.learn.train_from_demos` on those files (``nfnav train``'s code):
   the held-out RMSE before and after, the learned network written to ``--out``.
3. **The behaviour alone.** On every start of every built-in world, the behaviour locked
   (BBFH's ``lock_behaviour``, the thesis's figs 3.13-3.16) for ``--locked-s`` seconds with
   the hand-tuned network, with the learned one, and with the expert itself driving. Wall
   following is scored by the distance from the body centre to the followed wall (true
   geometry, :func:`core.learn.wall_distance_m`) over the cycles with a wall within reach:
   its RMSE about the expert's set distance, its mean and standard deviation, and the share
   of cycles with a wall within reach; obstacle avoidance by the closest approach and
   collisions; goal seeking by the time to the goal. Every run also reports collisions,
   path length and steering variation.
4. **The whole navigator.** Every scenario of every built-in world, BBFH (no planner: the
   behaviours decide) with the hand-tuned network and with the learned one, same seeds:
   success, time, path length, collisions, steering variation (the target: the
   learned one matches the hand-tuned success with steering variation no worse than 1.1x).

Runs are independent jobs (spread over ``--workers`` processes), so the numbers do not
depend on the number of workers. The default run takes about 40 s on two quiet cores (up to
two minutes when they are shared with other work).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from core.bench.episode import EpisodeConfig, run_episode
from core.bench.names import LEARN_BEHAVIOURS, add_learn_bench_arguments
from core.learn import (
    ExpertParams,
    FitParams,
    ScriptedExpert,
    TrainConfig,
    TrueGeometry,
    locked_bbfh,
    record_expert_demo,
    train_from_demos,
    wall_distance_m,
)
from core.learn.fit import METHODS
from core.maps import Goal, Map, StartPose
from core.robots import load_robot
from core.sim import SimConfig, parse_noise

__all__ = [
    "BUILTIN_WORLDS",
    "DEMO_SCENARIOS",
    "DemoScenario",
    "LearnBenchConfig",
    "RunJob",
    "learn_bench",
    "main",
    "run_job",
]

#: The built-in worlds the networks are compared on (their ``maps/*.json`` names).
BUILTIN_WORLDS = (
    "parallel_walls",
    "cluttered",
    "double_walls",
    "u_trap",
    "rooms",
    "narrow_passages",
    "maze_corner",
    "maze_middle",
    "autolab16",
)


@dataclass(frozen=True, slots=True)
class DemoScenario:
    """Where the expert demonstrates: a built-in world and a start pose (deg)."""

    world: str
    x_m: float
    y_m: float
    heading_deg: float


#: Demonstration starts per behaviour: beside walls, in rooms and in clutter.
DEMO_SCENARIOS: dict[str, tuple[DemoScenario, ...]] = {
    "wall_following_left": (
        DemoScenario("rooms", -4.5, -4.5, 0.0),
        DemoScenario("parallel_walls", -7.0, -3.0, 11.0),
        DemoScenario("cluttered", -7.5, -7.5, 45.0),
        DemoScenario("maze_corner", -6.4, -6.4, 0.0),
        DemoScenario("double_walls", 0.0, -5.5, 90.0),
    ),
    "wall_following_right": (
        DemoScenario("rooms", -4.5, 4.5, 0.0),
        DemoScenario("parallel_walls", -7.0, 3.0, -11.0),
        DemoScenario("cluttered", -7.5, -7.5, 45.0),
        DemoScenario("maze_corner", -6.4, -6.4, 90.0),
        DemoScenario("double_walls", 0.0, 5.5, -90.0),
    ),
    "obstacle_avoidance": (
        DemoScenario("cluttered", -7.5, -7.5, 45.0),
        DemoScenario("rooms", -4.5, -4.5, 0.0),
        DemoScenario("maze_middle", -6.4, -6.4, 45.0),
        DemoScenario("autolab16", -5.0, -5.0, 45.0),
        DemoScenario("narrow_passages", -7.5, 0.0, 0.0),
    ),
    "goal_seeking": (
        DemoScenario("parallel_walls", -8.0, 0.0, 90.0),
        DemoScenario("cluttered", -7.5, -7.5, -90.0),
        DemoScenario("u_trap", 0.0, -6.0, 180.0),
        DemoScenario("rooms", -4.5, -4.5, 135.0),
        DemoScenario("double_walls", 0.0, -5.5, 0.0),
    ),
}
assert set(DEMO_SCENARIOS) == set(LEARN_BEHAVIOURS)


@dataclass(frozen=True, slots=True)
class LearnBenchConfig:
    """The benchmark's settings (module docstring); ``robots`` alternate over the
    demonstrations and are each compared on every world."""

    behaviour: str = "wall_following_left"
    method: str = "hybrid"
    demo_s: float = 60.0
    locked_s: float = 60.0
    max_time_s: float = 300.0
    robots: tuple[str, ...] = ("car", "p3at")
    noise: str = "none"
    seed: int = 0
    holdout: float = 0.2
    workers: int = 2
    worlds: tuple[str, ...] = BUILTIN_WORLDS
    expert: ExpertParams = field(default_factory=ExpertParams)
    fit: FitParams = field(default_factory=FitParams)


@dataclass(frozen=True, slots=True)
class RunJob:
    """One run: ``kind`` ``locked`` (the behaviour alone) or ``navigator`` (BBFH whole);
    ``network`` ``hand-tuned``, ``learned`` (from ``learned_path``) or ``expert`` (the
    expert drives: locked runs only)."""

    kind: str
    world: str
    start: str
    goal: str
    robot: str
    network: str
    behaviour: str
    learned_path: str
    max_time_s: float
    noise: str
    seed: int
    expert: ExpertParams


class _WallTracker:
    """Observer: the true distance to the followed wall each cycle (None: no wall near)."""

    def __init__(self, left: bool, search_range_m: float, overlap_deg: float) -> None:
        self.left = left
        self.search_range_m = search_range_m
        self.overlap_deg = overlap_deg
        self.distances: list[float | None] = []
        self._geometry: TrueGeometry | None = None

    def on_start(self, loop: Any) -> None:
        self._geometry = TrueGeometry(loop.sim.world_map)

    def on_cycle(self, loop: Any, cycle: Any) -> None:
        assert self._geometry is not None
        self.distances.append(
            wall_distance_m(
                self._geometry,
                cycle.true_pose,
                loop.sim.robot,
                self.left,
                self.search_range_m,
                self.overlap_deg,
            )
        )

    def on_end(self, loop: Any, reason: str) -> None:
        pass


def _load_world(name: str) -> Map:
    """A built-in world by name (``core/maps/builtin/NAME.json``)."""
    from core.bench.runner import default_maps_dir
    from core.maps import load_map

    path = default_maps_dir() / f"{name}.json"
    if not path.is_file():
        names = sorted(q.stem for q in default_maps_dir().glob("*.json"))
        raise ValueError(f"{name!r} is not a built-in world (built-in: {', '.join(names)})")
    return load_map(path)


def run_job(job: RunJob) -> dict[str, object]:
    """Run one job; a JSON-ready row of its measures."""
    from core.nav.bbfh import BBFHNavigator
    from core.nav.behaviour_params import apply_behaviour_params

    world = _load_world(job.world)
    start = world.start(job.start)
    goal = world.goal(job.goal)
    if job.kind == "locked" and job.behaviour != "goal_seeking":
        goal = Goal("none", 1e4, 1e4)  # the behaviour runs its whole time
    robot = load_robot(job.robot)
    nav = locked_bbfh(robot, job.behaviour) if job.kind == "locked" else BBFHNavigator(robot)
    if job.network == "learned":
        apply_behaviour_params(nav, {job.behaviour: job.learned_path})
    driver = None
    if job.kind == "locked" and job.network == "expert":
        driver = ScriptedExpert(job.behaviour, job.expert)
    tracker = None
    if job.behaviour.startswith("wall_following") and job.kind == "locked":
        tracker = _WallTracker(
            job.behaviour.endswith("left"), job.expert.search_range_m, job.expert.side_overlap_deg
        )
    res = run_episode(
        world,
        robot,
        start,
        goal,
        nav,
        SimConfig(noise=parse_noise(job.noise), seed=job.seed),
        EpisodeConfig(max_time_s=job.max_time_s),
        noise_label=job.noise,
        observer=tracker,
        driver=driver,
    )
    row: dict[str, object] = {
        "kind": job.kind,
        "world": job.world,
        "start": job.start,
        "goal": job.goal,
        "robot": job.robot,
        "network": job.network,
        "success": res.success,
        "collisions": res.collisions,
        "time_s": round(res.time_s, 2),
        "path_length_m": round(res.path_length_m, 2),
        "steer_variation_rad": round(res.steer_variation_rad, 3),
        "min_clearance_m": (
            round(res.min_clearance_m, 3) if math.isfinite(res.min_clearance_m) else None
        ),
    }
    if tracker is not None:
        near = [d for d in tracker.distances if d is not None]
        target = job.expert.wall_distance_m
        row["wall_cycles"] = len(near)
        row["cycles"] = len(tracker.distances)
        row["wall_sq_error_sum"] = sum((d - target) ** 2 for d in near)
        row["wall_sum_m"] = sum(near)
        row["wall_sq_sum"] = sum(d * d for d in near)
    return row


def _jobs(config: LearnBenchConfig, learned_path: str, worlds: Sequence[Map]) -> list[RunJob]:
    jobs: list[RunJob] = []
    for world in worlds:
        for robot in config.robots:
            for start, goal_ in world.scenario_pairs():
                goal = goal_.name
                for network in ("hand-tuned", "learned", "expert"):
                    jobs.append(
                        RunJob(
                            "locked",
                            world.name,
                            start.name,
                            goal,
                            robot,
                            network,
                            config.behaviour,
                            learned_path,
                            config.locked_s,
                            config.noise,
                            config.seed,
                            config.expert,
                        )
                    )
            for s, g in world.scenario_pairs():
                for network in ("hand-tuned", "learned"):
                    jobs.append(
                        RunJob(
                            "navigator",
                            world.name,
                            s.name,
                            g.name,
                            robot,
                            network,
                            config.behaviour,
                            learned_path,
                            config.max_time_s,
                            config.noise,
                            config.seed,
                            config.expert,
                        )
                    )
    return jobs


def _run_all(jobs: Sequence[RunJob], workers: int) -> list[dict[str, object]]:
    if workers <= 1:
        return [run_job(j) for j in jobs]
    # Longest first (the whole navigator's runs), so no worker is left with one at the end.
    order = sorted(range(len(jobs)), key=lambda i: jobs[i].kind != "navigator")
    with ProcessPoolExecutor(max_workers=workers) as pool:
        rows = list(pool.map(run_job, [jobs[i] for i in order], chunksize=1))
    out: list[dict[str, object]] = [{} for _ in jobs]
    for i, row in zip(order, rows, strict=True):
        out[i] = row
    return out


def _mean(values: Sequence[float]) -> float | None:
    return round(statistics.fmean(values), 4) if values else None


def _num(row: dict[str, object], key: str) -> float:
    value = row.get(key)
    return float(value) if isinstance(value, int | float) else 0.0


def _summary(rows: Sequence[dict[str, object]], kind: str) -> dict[str, dict[str, object]]:
    out: dict[str, dict[str, object]] = {}
    for network in ("hand-tuned", "learned", "expert"):
        rs = [r for r in rows if r["kind"] == kind and r["network"] == network]
        if not rs:
            continue
        ok = [r for r in rs if r["success"]]
        entry: dict[str, object] = {
            "runs": len(rs),
            "successes": len(ok),
            "runs_with_collisions": sum(1 for r in rs if _num(r, "collisions") > 0),
            "collisions": int(sum(_num(r, "collisions") for r in rs)),
            "mean_time_s": _mean([_num(r, "time_s") for r in ok]),
            "mean_path_length_m": _mean([_num(r, "path_length_m") for r in rs]),
            "mean_steer_variation_rad": _mean([_num(r, "steer_variation_rad") for r in rs]),
            "min_clearance_m": min(
                (float(v) for r in rs if isinstance(v := r.get("min_clearance_m"), float)),
                default=None,
            ),
        }
        if kind == "locked" and any("wall_cycles" in r for r in rs):
            n = sum(_num(r, "wall_cycles") for r in rs)
            total = sum(_num(r, "cycles") for r in rs)
            if n > 0:
                mean = sum(_num(r, "wall_sum_m") for r in rs) / n
                var = max(0.0, sum(_num(r, "wall_sq_sum") for r in rs) / n - mean * mean)
                rmse = math.sqrt(sum(_num(r, "wall_sq_error_sum") for r in rs) / n)
                entry.update(
                    wall_distance_rmse_m=round(rmse, 4),
                    wall_distance_mean_m=round(mean, 4),
                    wall_distance_std_m=round(math.sqrt(var), 4),
                    wall_in_reach=round(n / total, 4) if total else None,
                )
        out[network] = entry
    return out


def learn_bench(config: LearnBenchConfig, out_dir: Path) -> dict[str, object]:
    """Demonstrate, train, compare (module docstring); files go to ``out_dir``."""
    from core.fuzzy import save_network

    t0 = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    scenarios = DEMO_SCENARIOS.get(config.behaviour)
    if scenarios is None:
        raise ValueError(
            f"no demonstration scenarios for {config.behaviour!r}: choose one of "
            f"{', '.join(DEMO_SCENARIOS)}"
        )
    if config.demo_s * len(scenarios) > 300.0 + 1e-9:
        print(
            f"note: {config.demo_s * len(scenarios):.0f} s of demonstrations, more than the "
            "target of 5 minutes",
            file=sys.stderr,
        )
    demo_paths: list[str] = []
    demos: list[dict[str, object]] = []
    sim = SimConfig(noise=parse_noise(config.noise), seed=config.seed)
    for i, sc in enumerate(scenarios):
        world = _load_world(sc.world)
        robot = load_robot(config.robots[i % len(config.robots)])
        path = out_dir / f"demo_{i}_{sc.world}_{robot.name}.mcap"
        start = StartPose(f"demo{i}", sc.x_m, sc.y_m, math.radians(sc.heading_deg))
        goal = world.goals[0] if config.behaviour == "goal_seeking" else Goal("none", 1e4, 1e4)
        res = record_expert_demo(
            path,
            world,
            robot,
            start,
            goal,
            config.behaviour,
            max_time_s=config.demo_s,
            sim_config=replace(sim, seed=config.seed + i),
            params=config.expert,
        )
        demo_paths.append(str(path))
        demos.append(
            {
                "file": path.name,
                "world": sc.world,
                "robot": robot.name,
                "time_s": round(res.time_s, 1),
                "collisions": res.collisions,
            }
        )
    t_demo = time.perf_counter() - t0
    trained = train_from_demos(
        demo_paths,
        TrainConfig(
            config.behaviour,
            holdout=config.holdout,
            seed=config.seed,
            fit=replace(config.fit, method=config.method),  # type: ignore[arg-type]
        ),
    )
    learned_path = out_dir / f"{config.behaviour}_learned.json"
    save_network(trained.network, learned_path, fit=trained.fit_report().to_dict())
    t_train = time.perf_counter() - t0 - t_demo
    worlds = [_load_world(w) for w in config.worlds]
    rows = _run_all(_jobs(config, str(learned_path), worlds), config.workers)
    wall_s = time.perf_counter() - t0
    locked = _summary(rows, "locked")
    whole = _summary(rows, "navigator")
    target: dict[str, object] = {}
    if "hand-tuned" in whole and "learned" in whole:
        hand, learned = whole["hand-tuned"], whole["learned"]
        hv, lv = hand["mean_steer_variation_rad"], learned["mean_steer_variation_rad"]
        ratio = (
            round(float(lv) / float(hv), 3)
            if isinstance(hv, float) and isinstance(lv, float) and hv > 0
            else None
        )
        hand_ok, learned_ok = int(_num(hand, "successes")), int(_num(learned, "successes"))
        target = {
            "success_matches": learned_ok >= hand_ok,
            "steer_variation_ratio": ratio,
            "met": bool(learned_ok >= hand_ok and ratio is not None and ratio <= 1.1),
        }
    return {
        "behaviour": config.behaviour,
        "method": config.method,
        "robots": list(config.robots),
        "noise": config.noise,
        "seed": config.seed,
        "demos": demos,
        "demo_s": round(
            sum(float(d["time_s"]) for d in demos if isinstance(d["time_s"], float)), 1
        ),
        "training": trained.to_json(),
        "learned_network": str(learned_path),
        "locked": locked,
        "navigator": whole,
        "target": target,
        "runs": rows,
        "wall_s": {
            "demos": round(t_demo, 1),
            "training": round(t_train, 1),
            "total": round(wall_s, 1),
        },
        "workers": config.workers,
    }


def _fmt(value: object, digits: int = 2) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def _rmse_text(outputs: list[str], values: list[float | None]) -> str:
    return ", ".join(f"{o} {_fmt(v, 3)}" for o, v in zip(outputs, values, strict=True))


def print_report(doc: dict[str, object]) -> None:
    """The benchmark's numbers as plain text: the fit, then one line per network and kind
    of run (the behaviour alone: its own measure; the whole navigator: success)."""
    training = doc["training"]
    demos = doc["demos"]
    assert isinstance(training, dict) and isinstance(demos, list)
    rmse = training["rmse"]
    outputs = list(training["outputs"])
    print(
        f"{doc['behaviour']}: {training['pairs']} demonstration cycles ({doc['demo_s']} s in "
        f"{len(demos)} recordings by the scripted expert), method {doc['method']}, "
        f"{training['train_pairs']} training / {training['held_out_pairs']} held-out pairs"
    )
    for part in ("train", "held_out"):
        r = rmse[part]
        print(
            f"  RMSE {part:8s} before {_rmse_text(outputs, r['before'])}"
            f"  after {_rmse_text(outputs, r['after'])}"
        )
    alone_reaches = doc["behaviour"] == "goal_seeking"
    for kind, title in (("locked", "behaviour alone"), ("navigator", "whole navigator")):
        table = doc[kind]
        assert isinstance(table, dict)
        print(f"{title}:")
        for network, e in table.items():
            reached = (
                f"{e['successes']}/{e['runs']} reached, "
                if kind == "navigator" or alone_reaches
                else f"{e['runs']} runs, "
            )
            extra = f", closest {_fmt(e['min_clearance_m'], 3)} m"
            if "wall_distance_rmse_m" in e:
                mean, std = e["wall_distance_mean_m"], e["wall_distance_std_m"]
                extra += (
                    f", wall distance RMSE {_fmt(e['wall_distance_rmse_m'], 3)} m (mean "
                    f"{_fmt(mean, 3)}, std {_fmt(std, 3)}, in reach {_fmt(e['wall_in_reach'], 2)})"
                )
            time_text = f"time {_fmt(e['mean_time_s'], 1)} s, " if e["successes"] else ""
            print(
                f"  {network:10s} {reached}collisions {e['collisions']} in "
                f"{e['runs_with_collisions']} runs, {time_text}path "
                f"{_fmt(e['mean_path_length_m'], 1)} m, steering variation "
                f"{_fmt(e['mean_steer_variation_rad'], 2)} rad{extra}"
            )
    print(f"target: {json.dumps(doc['target'])}")
    print(f"wall time: {json.dumps(doc['wall_s'])}")


def build_parser() -> argparse.ArgumentParser:
    """``python -m core.bench.learn_bench``'s parser (the options of ``nfnav bench-learn``)."""
    p = argparse.ArgumentParser(
        prog="python -m core.bench.learn_bench",
        description="learned behaviour networks against the hand-tuned ones",
    )
    add_learn_bench_arguments(p)
    return p


def run_from_args(args: argparse.Namespace) -> int:
    """Run with parsed options; 2 on bad input (message on stderr)."""
    if args.behaviour not in DEMO_SCENARIOS:
        print(f"error: --behaviour {args.behaviour!r}: choose one of {', '.join(DEMO_SCENARIOS)}",
              file=sys.stderr)  # fmt: skip
        return 2
    if args.method not in METHODS:
        print(f"error: --method {args.method!r}: choose one of {', '.join(METHODS)}",
              file=sys.stderr)  # fmt: skip
        return 2
    if args.workers < 1 or args.demo_s <= 0 or args.locked_s <= 0 or args.max_time <= 0:
        print("error: --workers, --demo-s, --locked-s and --max-time must be positive",
              file=sys.stderr)  # fmt: skip
        return 2
    expert, fit = ExpertParams(), FitParams()
    try:
        if args.wall_distance is not None:
            expert = replace(expert, wall_distance_m=args.wall_distance)
        if args.ridge is not None:
            fit = replace(fit, ridge_per_sample=args.ridge)
        if args.epochs is not None:
            fit = replace(fit, epochs=args.epochs)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    robots = tuple(r for r in args.robots.split(",") if r)
    worlds = tuple(w for w in args.worlds.split(",") if w) if args.worlds else BUILTIN_WORLDS
    try:
        for r in robots:
            load_robot(r)
        parse_noise(args.noise)
        for w in worlds:
            _load_world(w)
    except Exception as exc:  # the loaders' messages say what is wrong
        print(f"error: {exc}", file=sys.stderr)
        return 2
    config = LearnBenchConfig(
        behaviour=args.behaviour,
        method=args.method,
        demo_s=args.demo_s,
        locked_s=args.locked_s,
        max_time_s=args.max_time,
        robots=robots,
        noise=args.noise,
        seed=args.seed,
        workers=args.workers,
        worlds=worlds,
        expert=expert,
        fit=fit,
    )
    if args.out:
        doc = learn_bench(config, Path(args.out))
    else:
        with tempfile.TemporaryDirectory(prefix="nfnav-learn-") as tmp:
            doc = learn_bench(config, Path(tmp))
            doc["learned_network"] = "(temporary; give --out DIR to keep it)"
    if args.json:
        print(json.dumps(doc))
    else:
        print_report(doc)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return run_from_args(build_parser().parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
