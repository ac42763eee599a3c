"""The BARN sample as maps, its episode protocol and its score.

Each BARN world becomes a :class:`~core.maps.model.Map` in the Gazebo world frame (metres,
x east, y north): one disc obstacle per cylinder of ``world_<i>_cylinders.csv`` (the field
and the containment U around the start), the protocol's start (x, y, heading) =
(-2.25, 3.0, 1.57 rad) facing +y and goal (-2.25, 13.0). The field spans x in [-4.5, 0],
y in [0, 9.6]; the map's walled bounds sit well outside it (x in [-6.5, 2], y in [-1, 15])
so that the open space above the field, where the goal lies, is reachable and the walls
never matter to the result.

Protocol (:data:`BARN_PROTOCOL`): an episode ends at success (true distance to the goal
within 1.0 m), at the first collision, or after 100 s. Score of one run:
``success * OT / clip(T, 2 OT, 8 OT)`` with ``OT`` the world's optimal time from
``index.csv`` and ``T`` the episode's time. The published DWA (move_base) baseline for each
world is kept beside the map (:class:`BarnWorld`).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from core.bench.episode import EpisodeConfig, EpisodeResult
from core.datasets import data_dir
from core.maps.model import Bounds, Goal, Map, Obstacle, StartPose

__all__ = [
    "BARN_PROTOCOL",
    "BarnWorld",
    "barn_score",
    "barn_table",
    "default_barn_dir",
    "load_barn",
]

BARN_START = StartPose("barn_start", -2.25, 3.0, 1.57)
BARN_GOAL = Goal("barn_goal", -2.25, 13.0)
BARN_BOUNDS = Bounds(-6.5, -1.0, 2.0, 15.0)
BARN_PROTOCOL = EpisodeConfig(
    max_time_s=100.0, success_radius_m=1.0, end_within_m=1.0, end_on_collision=True
)


@dataclass(frozen=True, slots=True)
class BarnWorld:
    """One BARN world: the map, its optimal time (s) and the published DWA baseline."""

    index: int
    world_map: Map
    optimal_time_s: float
    path_length_m: float
    dwa_success: float
    dwa_collision: float
    dwa_timeout: float
    dwa_score: float


def barn_score(success: bool, time_s: float, optimal_time_s: float) -> float:
    """BARN's score of one run: ``success * OT / clip(T, 2 OT, 8 OT)``."""
    if not success:
        return 0.0
    clipped = min(max(time_s, 2.0 * optimal_time_s), 8.0 * optimal_time_s)
    return optimal_time_s / clipped


def default_barn_dir() -> Path:
    """The shipped BARN sample (``data/barn``, :func:`core.datasets.data_dir`)."""
    return data_dir("barn")


def _read_cylinders(path: Path) -> tuple[Obstacle, ...]:
    obstacles: list[Obstacle] = []
    with path.open() as fh:
        for line in fh:
            text = line.strip()
            if not text or text.startswith("#"):
                continue
            x, y, r = (float(v) for v in text.split(",")[:3])
            obstacles.append(Obstacle("circle", ((x, y),), radius_m=r, id=f"c{len(obstacles)}"))
    return tuple(obstacles)


def _float(row: dict[str, str], key: str) -> float:
    text = (row.get(key) or "").strip()
    return float(text) if text else math.nan


def load_barn(directory: str | Path, worlds: list[int] | None = None) -> list[BarnWorld]:
    """Every world listed in ``index.csv`` (or only ``worlds``), in the index's order.

    Raises ``FileNotFoundError`` when the folder or a world's cylinder file is missing.
    """
    root = Path(directory)
    index_path = root / "index.csv"
    if not index_path.is_file():
        raise FileNotFoundError(f"{root}: no BARN index.csv")
    out: list[BarnWorld] = []
    with index_path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    for row in rows:
        i = int(row["world"])
        if worlds is not None and i not in worlds:
            continue
        cyl = root / f"world_{i}_cylinders.csv"
        if not cyl.is_file():
            raise FileNotFoundError(f"{cyl}: missing")
        world_map = Map(
            name=f"barn_{i}",
            bounds=BARN_BOUNDS,
            obstacles=_read_cylinders(cyl),
            starts=(BARN_START,),
            goals=(BARN_GOAL,),
            boundary_walls=True,
            robot="p3at",
            description=f"BARN world {i} (cylinders as discs)",
            source=str(cyl),
        )
        out.append(
            BarnWorld(
                index=i,
                world_map=world_map,
                optimal_time_s=_float(row, "barn_optimal_time_s"),
                path_length_m=_float(row, "barn_path_length_m"),
                dwa_success=_float(row, "dwa_success"),
                dwa_collision=_float(row, "dwa_collision"),
                dwa_timeout=_float(row, "dwa_timeout"),
                dwa_score=_float(row, "dwa_metric_clip2x8x"),
            )
        )
    return out


def barn_table(
    worlds: Sequence[BarnWorld], results: Iterable[EpisodeResult]
) -> list[dict[str, object]]:
    """Per world and controller: our rates and mean score beside the published DWA's."""
    by_key: dict[tuple[str, str], list[EpisodeResult]] = {}
    for r in results:
        by_key.setdefault((r.map, r.label), []).append(r)
    rows: list[dict[str, object]] = []
    for w in worlds:
        for (name, controller), rs in sorted(by_key.items()):
            if name != w.world_map.name:
                continue
            n = len(rs)
            scores = [r.barn_score or 0.0 for r in rs]
            rows.append(
                {
                    "world": w.index,
                    "controller": controller,
                    "runs": n,
                    "success_rate": round(sum(r.success for r in rs) / n, 4),
                    "collision_rate": round(sum(r.collisions > 0 for r in rs) / n, 4),
                    "timeout_rate": round(
                        sum(not r.success and r.collisions == 0 for r in rs) / n, 4
                    ),
                    "barn_score": round(sum(scores) / n, 4),
                    "dwa_success": w.dwa_success,
                    "dwa_collision": w.dwa_collision,
                    "dwa_score": w.dwa_score,
                }
            )
    return rows
