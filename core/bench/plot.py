"""Trajectory plots (matplotlib, headless Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Polygon

from core.bench.episode import EpisodeResult
from core.maps.model import Goal, Map, StartPose


def draw_map(ax: Axes, world_map: Map) -> None:
    b = world_map.bounds
    ax.plot(
        [b.xmin_m, b.xmax_m, b.xmax_m, b.xmin_m, b.xmin_m],
        [b.ymin_m, b.ymin_m, b.ymax_m, b.ymax_m, b.ymin_m],
        color="0.2",
        lw=1.5 if world_map.boundary_walls else 0.5,
    )
    for ob in world_map.obstacles:
        if ob.kind == "polygon":
            ax.add_patch(Polygon(list(ob.points), closed=True, fc="0.45", ec="0.2", lw=0.5))
        elif ob.kind == "circle":
            ax.add_patch(Circle(ob.points[0], ob.radius_m, fc="0.45", ec="0.2", lw=0.5))
        else:
            xs, ys = zip(*ob.points, strict=True)
            ax.plot(xs, ys, color="0.3", lw=max(1.0, ob.thickness_m * 20))
    ax.set_xlim(b.xmin_m - 0.3, b.xmax_m + 0.3)
    ax.set_ylim(b.ymin_m - 0.3, b.ymax_m + 0.3)
    ax.set_aspect("equal")


def plot_episodes(
    world_map: Map,
    start: StartPose,
    goal: Goal,
    results: list[EpisodeResult],
    path: str | Path,
) -> Path:
    """Trajectories of one or more episodes over the map, written as a PNG."""
    fig, ax = plt.subplots(figsize=(7, 7), dpi=110)
    draw_map(ax, world_map)
    for res in results:
        if res.trace is None:
            continue
        label = f"{res.controller} ({'ok' if res.success else 'fail'}, {res.collisions} coll.)"
        ax.plot(res.trace.x_m, res.trace.y_m, lw=1.6, label=label)
    ax.plot(start.x_m, start.y_m, "o", color="tab:green", ms=8, label=f"start {start.name}")
    ax.plot(goal.x_m, goal.y_m, "*", color="tab:red", ms=13, label=f"goal {goal.name}")
    ax.set_title(f"{world_map.name}: {start.name} -> {goal.name}")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best", fontsize=8)
    out = Path(path)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out
