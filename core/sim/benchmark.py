"""Cost of the simulator's share of a 10 Hz control cycle: ``step(cmd, 0.1)`` + ``sense()``.

Run ``python -m core.sim.benchmark`` (add ``--cycles N``). Two seeded synthetic worlds:
``clutter-50`` (20 x 20 m, 50 boxes) and ``cells-3000`` (a 20 x 20 m room grid drawn as
0.1 m cells plus blocks, about 3000 rectangles, as a bitmap import produces). The robot
wanders: seeded turns, and a turn on the spot while its front sonars see something close.
Times are this thread's CPU time in microseconds per cycle, best of three passes, so other
processes competing for the cores inflate them less than they would wall-clock time.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import numpy as np

from core.maps.model import Bounds, Map, Obstacle, rectangle
from core.robots import load_robot
from core.sim.noise import parse_noise
from core.sim.simulator import SimConfig, Simulator
from core.types import Command, Pose2D

__all__ = ["BenchResult", "cell_world", "clutter_world", "run_benchmark"]


@dataclass(frozen=True, slots=True)
class BenchResult:
    world: str
    obstacles: int
    config: str
    build_ms: float
    step_us: float
    sense_us: float
    collisions: int

    @property
    def cycle_us(self) -> float:
        return self.step_us + self.sense_us


def clutter_world(count: int = 50, seed: int = 1) -> Map:
    """A 20 x 20 m walled square with ``count`` boxes, the centre 3 x 3 m kept free."""
    rng = np.random.default_rng(seed)
    boxes: list[Obstacle] = []
    while len(boxes) < count:
        x, y = rng.uniform(-9.5, 8.5, 2)
        w, h = rng.uniform(0.2, 1.2, 2)
        if max(abs(x + w / 2), abs(y + h / 2)) < 2.0:
            continue
        boxes.append(rectangle(x, y, x + w, y + h))
    return Map("clutter-50", Bounds(-10, -10, 10, 10), tuple(boxes))


def cell_world(seed: int = 2, cell_m: float = 0.1) -> Map:
    """A 4 x 4 grid of 5 m rooms with doors, walls and blocks made of ``cell_m`` squares."""
    rng = np.random.default_rng(seed)
    n = round(20.0 / cell_m)
    occupied = np.zeros((n, n), dtype=bool)
    room = n // 4
    for k in range(5):
        line = min(k * room, n - 1)
        occupied[line, :] = True
        occupied[:, line] = True
    for k in range(4):  # a 1 m door in every wall segment
        for j in range(1, 4):
            lo = k * room + room // 2 - 5
            occupied[j * room, lo : lo + 10] = False
            occupied[lo : lo + 10, j * room] = False
    for _ in range(260):  # 2 x 2 cell blocks, away from the start
        i, j = rng.integers(2, n - 3, 2)
        if abs(i - n // 2 - room // 2) < 10 and abs(j - n // 2 - room // 2) < 10:
            continue
        occupied[i : i + 2, j : j + 2] = True
    cells = tuple(
        rectangle(
            -10 + j * cell_m, -10 + i * cell_m, -10 + (j + 1) * cell_m, -10 + (i + 1) * cell_m
        )
        for i, j in zip(*np.nonzero(occupied), strict=True)
    )
    return Map("cells-3000", Bounds(-10, -10, 10, 10), cells, boundary_walls=False)


def _time_world(
    world: Map, start: Pose2D, config: SimConfig, label: str, cycles: int
) -> BenchResult:
    robot = load_robot("p3at")
    t0 = time.perf_counter()
    sim = Simulator(world, robot, start, config)
    build_ms = 1e3 * (time.perf_counter() - t0)
    rng = np.random.default_rng(0)
    turns = [float(w) for w in rng.uniform(-0.8, 0.8, cycles)]
    best_step = best_sense = float("inf")
    for _ in range(3):
        sim.reset(start)
        step_s = sense_s = 0.0
        command = Command(0.5, 0.0)
        for turn in turns:
            t0 = time.thread_time()
            sim.step(command, 0.1)
            t1 = time.thread_time()
            scan = sim.sense()
            sense_s += time.thread_time() - t1
            step_s += t1 - t0
            # Wander: turn on the spot while something is close ahead, else cruise.
            blocked = float(scan.ranges_m[2:6].min()) < 0.7
            command = Command(0.0, 1.0) if blocked else Command(0.5, turn)
        best_step = min(best_step, step_s)
        best_sense = min(best_sense, sense_s)
    return BenchResult(
        world.name,
        len(world.obstacles),
        label,
        build_ms,
        1e6 * best_step / cycles,
        1e6 * best_sense / cycles,
        sim.collisions,
    )


def run_benchmark(cycles: int = 300) -> list[BenchResult]:
    """Time every world under the default, a coarser substep, noise, and firing order."""
    configs = {
        "default (dt 0.02)": SimConfig(),
        "dt 0.05": SimConfig(physics_dt_s=0.05),
        "noise mult+dropout+specular": SimConfig(
            noise=parse_noise("mult:0.1,dropout:0.02,specular:70")
        ),
        "firing order": SimConfig(firing_order=True),
    }
    worlds = ((clutter_world(), Pose2D(0.0, 0.0, 0.3)), (cell_world(), Pose2D(2.5, 2.5, 0.3)))
    return [
        _time_world(world, start, config, label, cycles)
        for world, start in worlds
        for label, config in configs.items()
    ]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--cycles", type=int, default=300, help="control cycles per pass")
    args = parser.parse_args(argv)
    print(
        f"{'world':12} {'rects':>5} {'config':28} {'build ms':>8} {'step us':>8} "
        f"{'sense us':>8} {'cycle us':>8} {'hits':>4}"
    )
    for r in run_benchmark(args.cycles):
        print(
            f"{r.world:12} {r.obstacles:5d} {r.config:28} {r.build_ms:8.1f} {r.step_us:8.1f} "
            f"{r.sense_us:8.1f} {r.cycle_us:8.1f} {r.collisions:4d}"
        )


if __name__ == "__main__":
    main()
