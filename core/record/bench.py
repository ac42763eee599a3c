"""What recording costs: file size per minute of run and time per control cycle.

    python -m core.record.bench [--repeats N] [--json]

Runs each case of :data:`CASES` (built-in worlds, the same seeds ``nfnav run`` uses) without
and with an :class:`~core.record.EpisodeRecorder`, ``repeats`` times each, and reports the
recording's bytes per minute of simulated time, :meth:`~core.record.Recorder.write_cycle`'s
median and 99th percentile (µs, wall clock), and the whole cost per cycle: the least CPU
time (``time.process_time``, so other processes on the machine count less) of the recorded
runs minus that of the plain runs, over the cycles (frames, ``explain()``, encoding,
compressing and writing together). Plain and recorded runs alternate. The numbers are in
docs/recording.md.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

__all__ = ["CASES", "Case", "CaseResult", "measure"]


@dataclass(frozen=True, slots=True)
class Case:
    """One run: a built-in world, robot, pose source and sensors (the map's scenario);
    ``explain=False`` records everything but the navigator's ``explain()``."""

    name: str
    map: str
    robot: str | None = None
    pose: str = "truth"
    sensors: str = "sonar"
    explain: bool = True


CASES: tuple[Case, ...] = (
    Case("cluttered, truth", "cluttered"),
    Case("cluttered, truth, no explain", "cluttered", explain=False),
    Case("cluttered, localiser", "cluttered", pose="estimate"),
    Case("autolab16 P3-AT, localiser + RSSI", "autolab16", pose="estimate"),
    Case("u_trap P3-AT, localiser, sonar+laser", "u_trap", "p3at", "estimate", "sonar+laser"),
)


@dataclass(frozen=True, slots=True)
class CaseResult:
    name: str
    sim_time_s: float
    cycles: int
    bytes: int
    bytes_per_min: float
    messages: int
    write_cycle_us_median: float
    write_cycle_us_p99: float
    cost_per_cycle_us: float
    plain_cycle_us: float


def _run(case: Case, path: Path | None) -> tuple[float, float, int, object]:
    from cli.args import resolve_goal, resolve_map, resolve_start, sim_config
    from core.bench.episode import EpisodeConfig, run_episode
    from core.plan.factory import make_controller
    from core.record import EpisodeRecorder, Recorder, RecordParams
    from core.robots import load_robot

    world = resolve_map(case.map, None, None)
    start = resolve_start(world, None)
    goal = resolve_goal(world, None, start)
    robot = load_robot(case.robot or world.robot)
    nav = make_controller("bbfh", robot, "map", "cone")
    sim = sim_config("none", 0, case.sensors, robot.name)
    cfg = EpisodeConfig()
    if path is None:
        t0 = time.process_time()
        res = run_episode(world, robot, start, goal, nav, sim, cfg, pose_source=case.pose)  # type: ignore[arg-type]
        return time.process_time() - t0, res.time_s, res.steps, None
    with Recorder(path, robot=robot, params=RecordParams(overwrite=True)) as rec:
        rec.write_map(world)
        t0 = time.process_time()
        res = run_episode(
            world, robot, start, goal, nav, sim, cfg, pose_source=case.pose,  # type: ignore[arg-type]
            observer=EpisodeRecorder(rec, explain=case.explain),
        )  # fmt: skip
        cpu = time.process_time() - t0
        stats = rec.stats()
    return cpu, res.time_s, res.steps, stats


def measure(case: Case, repeats: int = 3) -> CaseResult:
    """See the module docstring."""
    from core.record import RecorderStats

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.mcap"
        _run(case, None)  # compiled kernels and caches warm before timing
        plain = float("inf")
        best = None
        for _ in range(repeats):
            plain = min(plain, _run(case, None)[0])
            cpu, sim_time, steps, stats = _run(case, path)
            if best is None or cpu < best[0]:
                best = (cpu, sim_time, steps, stats, path.stat().st_size)
        assert best is not None
        cpu, sim_time, steps, stats, size = best
    assert isinstance(stats, RecorderStats)
    cycles = stats.cycles
    return CaseResult(
        name=case.name,
        sim_time_s=round(sim_time, 1),
        cycles=cycles,
        bytes=size,
        bytes_per_min=round(size / (sim_time / 60.0)),
        messages=stats.messages,
        write_cycle_us_median=round(stats.write_us_percentile(50), 1),
        write_cycle_us_p99=round(stats.write_us_percentile(99), 1),
        cost_per_cycle_us=round((cpu - plain) / cycles * 1e6, 1),
        plain_cycle_us=round(plain / max(steps, 1) * 1e6, 1),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    results = [measure(c, args.repeats) for c in CASES]
    if args.json:
        print(json.dumps([asdict(r) for r in results], indent=1))
        return
    print(
        "| run | sim time | cycles | file | per minute | write_cycle median / p99 | "
        "recording per cycle | loop per cycle |\n|---|---|---|---|---|---|---|---|"
    )
    for r in results:
        print(
            f"| {r.name} | {r.sim_time_s} s | {r.cycles} | {r.bytes / 1e3:.0f} kB | "
            f"{r.bytes_per_min / 1e6:.2f} MB | {r.write_cycle_us_median:.0f} / "
            f"{r.write_cycle_us_p99:.0f} µs | {r.cost_per_cycle_us:.0f} µs | "
            f"{r.plain_cycle_us:.0f} µs |"
        )


if __name__ == "__main__":
    main()
