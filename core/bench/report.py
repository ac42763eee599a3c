"""The benchmark report: Markdown tables and PNG plots (``nfnav bench --report DIR``).

Writes ``DIR/benchmarks.md`` and its plots under ``DIR/benchmarks/``. Besides the sweep's
tables (per controller, and BARN per world beside the published DWA baseline), it reruns a
few recorded episodes to reproduce the thesis's comparison figures (3.35-3.50):
trajectories per controller, steering and speed factor (speed / cruise speed) per
iteration, navigator compute time per iteration and cumulative power, on the cluttered
world; VFH against BBFH with 25 x 25 and 33 x 33 active windows (the grid's
``active_cells``); the narrow passages; and the cluttered world with the thesis's sonar
noise. Those episodes are seeded (seed 0), so the figures are reproducible. Every file is
written atomically (:mod:`core.atomic`): an interrupted run leaves the previous report or
plot, never half of one.
"""

from __future__ import annotations

import io
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from core.atomic import write_atomic
from core.bench.barn import BarnWorld, barn_table
from core.bench.episode import EpisodeConfig, EpisodeResult, run_episode
from core.bench.plot import plot_episodes
from core.bench.report_tables import groups, steering_section, summary_table, table
from core.bench.runner import summarise
from core.maps import Goal, Map, StartPose, load_map
from core.nav.base import Navigator
from core.nav.bbfh import BBFHNavigator
from core.nav.params import load_bbfh_params
from core.nav.registry import make_navigator
from core.nav.vfh import VFHNavigator, load_vfh_params
from core.robots import RobotSpec, load_robot
from core.sim import SimConfig, parse_noise

__all__ = ["ReportOptions", "write_report"]


@dataclass(frozen=True, slots=True)
class ReportOptions:
    """Which recorded episodes to rerun for the figures (maps from ``maps_dir``)."""

    maps_dir: Path = Path(__file__).resolve().parents[2] / "maps"
    figure_map: str = "cluttered"
    narrow_map: str = "narrow_passages"
    controllers: tuple[str, ...] = ("bbfh", "vfh", "vfhplus", "vff", "crbc")
    robot: str = "p3at"
    max_time_s: float = 300.0
    windows: tuple[int, ...] = (25, 33)


def _recorded(
    world_map: Map,
    robot: RobotSpec,
    make: Callable[[], Navigator],
    options: ReportOptions,
    noise: str = "none",
) -> EpisodeResult:
    start, goal = world_map.scenario_pairs()[0]
    return run_episode(
        world_map,
        robot,
        start,
        goal,
        make(),
        SimConfig(noise=parse_noise(noise), seed=0),
        EpisodeConfig(max_time_s=options.max_time_s, record=True),
        noise_label=noise,
    )


def _save_figure(fig: Figure, path: Path) -> None:
    """``fig.savefig(path)``, atomically (the format from the suffix, as savefig does)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.removeprefix(".") or None)
    write_atomic(path, buffer.getvalue())


def _episodes_plot(
    world_map: Map, start: StartPose, goal: Goal, results: list[EpisodeResult], path: Path
) -> Path:
    """:func:`plot_episodes` to ``path``, atomically: it writes to a file of its own, so it
    draws into a scratch folder and the result replaces ``path`` whole."""
    with tempfile.TemporaryDirectory(prefix="nfnav-plot-") as scratch:
        drawn = plot_episodes(world_map, start, goal, results, Path(scratch) / path.name)
        write_atomic(path, drawn.read_bytes())
    return path


def _series_plot(
    results: Sequence[EpisodeResult],
    series: Callable[[EpisodeResult], list[float]],
    ylabel: str,
    path: Path,
    labels: Sequence[str] | None = None,
) -> Path:
    fig, ax = plt.subplots(figsize=(7, 3.2), dpi=80)
    for i, res in enumerate(results):
        if res.trace is None:
            continue
        ax.plot(series(res), lw=1.0, label=labels[i] if labels else res.controller)
    ax.set_xlabel("iteration (0.1 s)")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    _save_figure(fig, path)
    plt.close(fig)
    return path


def _trace_figures(
    results: Sequence[EpisodeResult], prefix: str, plots: Path, robot: RobotSpec
) -> dict[str, Path]:
    cruise = robot.cruise_speed_mps
    return {
        "steering": _series_plot(
            results,
            lambda r: r.trace.steering if r.trace else [],
            "steering (rad, yaw rate x 1 s)",
            plots / f"{prefix}_steering.png",
        ),
        "speed": _series_plot(
            results,
            lambda r: [v / cruise for v in r.trace.speed_mps] if r.trace else [],
            "speed factor",
            plots / f"{prefix}_speed.png",
        ),
        "compute": _series_plot(
            results,
            lambda r: r.trace.step_time_us if r.trace else [],
            "navigator step (us)",
            plots / f"{prefix}_compute.png",
        ),
        "power": _series_plot(
            results,
            lambda r: r.trace.power if r.trace else [],
            "cumulative power (s)",
            plots / f"{prefix}_power.png",
        ),
    }


def _episode_rows(results: Sequence[EpisodeResult], labels: Sequence[str]) -> list[list[object]]:
    return [
        [
            label,
            "yes" if r.success else "no",
            r.collisions,
            r.time_s,
            r.path_length_m,
            r.steer_variation_rad,
            r.control_power,
            r.step_time_us["median"],
            r.min_clearance_m,
        ]
        for label, r in zip(labels, results, strict=True)
    ]


_EPISODE_HEADER = (
    "controller",
    "goal",
    "coll.",
    "time (s)",
    "path (m)",
    "steer var (rad)",
    "power (s)",
    "step (us)",
    "min clear (m)",
)


def _figure_section(
    title: str,
    world_map: Map,
    results: Sequence[EpisodeResult],
    labels: Sequence[str],
    prefix: str,
    plots: Path,
    robot: RobotSpec,
    series: bool,
) -> list[str]:
    start, goal = world_map.scenario_pairs()[0]
    traj = _episodes_plot(world_map, start, goal, list(results), plots / f"{prefix}_paths.png")
    lines = [f"## {title}", "", f"![{prefix} trajectories](benchmarks/{traj.name})", ""]
    lines += [*table(_EPISODE_HEADER, _episode_rows(results, labels)), ""]
    if series:
        for name, path in _trace_figures(results, prefix, plots, robot).items():
            lines += [f"![{prefix} {name}](benchmarks/{path.name})", ""]
    return lines


def _barn_section(
    worlds: Sequence[BarnWorld], results: Sequence[EpisodeResult], plots: Path
) -> list[str]:
    rows = barn_table(worlds, results)
    if not rows:
        return []
    controllers = sorted({str(r["controller"]) for r in rows})
    lines = [
        "## BARN sample beside DWA",
        "",
        "BARN protocol: success within 1.0 m of the goal, the first contact ends the run, 100 s;",
        "score = success * OT / clip(T, 2 OT, 8 OT). DWA: the published move_base baseline",
        "on a Jackal (ours run on the robot named in the runs above).",
        "",
    ]
    header = ["world", "DWA success", "DWA score"]
    for c in controllers:
        header += [f"{c} success", f"{c} score"]
    table_rows: list[list[object]] = []
    for w in worlds:
        row: list[object] = [w.index, w.dwa_success, w.dwa_score]
        for c in controllers:
            match = [r for r in rows if r["world"] == w.index and r["controller"] == c]
            row += [match[0]["success_rate"], match[0]["barn_score"]] if match else [None, None]
        table_rows.append(row)
    mean_row: list[object] = [
        "mean",
        sum(w.dwa_success for w in worlds) / len(worlds),
        sum(w.dwa_score for w in worlds) / len(worlds),
    ]
    for c in controllers:
        mine = [r for r in rows if r["controller"] == c]
        mean_row += [
            sum(float(str(r["success_rate"])) for r in mine) / max(len(mine), 1),
            sum(float(str(r["barn_score"])) for r in mine) / max(len(mine), 1),
        ]
    table_rows.append(mean_row)
    lines += [*table(header, table_rows), ""]
    fig, ax = plt.subplots(figsize=(8, 3.2), dpi=80)
    xs = range(len(worlds))
    width = 0.8 / (len(controllers) + 1)
    ax.bar([x - 0.4 for x in xs], [w.dwa_success for w in worlds], width, label="DWA")
    for k, c in enumerate(controllers):
        vals = [
            next(
                (
                    float(str(r["success_rate"]))
                    for r in rows
                    if r["world"] == w.index and r["controller"] == c
                ),
                0.0,
            )
            for w in worlds
        ]
        ax.bar([x - 0.4 + (k + 1) * width for x in xs], vals, width, label=c)
    ax.set_xticks(list(xs), [str(w.index) for w in worlds], fontsize=6)
    ax.set_xlabel("BARN world")
    ax.set_ylabel("success rate")
    ax.legend(fontsize=7, ncol=6)
    fig.tight_layout()
    _save_figure(fig, plots / "barn_success.png")
    plt.close(fig)
    return [*lines, "![BARN success per world](benchmarks/barn_success.png)", ""]


def write_report(
    out_dir: Path,
    results: Sequence[EpisodeResult],
    summary: dict[str, object],
    worlds: Sequence[BarnWorld] = (),
    workers: int = 1,
    options: ReportOptions | None = None,
    wall_s: float | None = None,
) -> Path:
    """Write ``out_dir/benchmarks.md`` and ``out_dir/benchmarks/*.png``; return the .md path.

    ``wall_s``: the sweep's wall-clock time, quoted in the header when given.
    """
    opts = options or ReportOptions()
    plots = out_dir / "benchmarks"
    plots.mkdir(parents=True, exist_ok=True)
    robot = load_robot(opts.robot)
    maps = sorted({r.map for r in results})
    seeds = len({r.seed for r in results})
    timing = f" in {wall_s:.0f} s" if wall_s is not None else ""
    lines = [
        "# Benchmarks",
        "",
        f"Generated by `nfnav bench --report`: {len(results)} runs on {workers} worker(s){timing}.",
        f"Controllers: {', '.join(sorted({r.controller for r in results}))}; robots: "
        f"{', '.join(sorted({r.robot for r in results}))}; sonar noise: "
        f"{', '.join(sorted({r.noise for r in results}))}; {seeds} seed(s).",
        f"Maps: {', '.join(maps) or 'none'}.",
        "",
        "Rates are over runs; SPL = success x shortest / max(path, shortest), the shortest path",
        "by A* on the map with obstacles grown by the robot's half width; steering variation",
        "and power as in `core.bench.episode`; min clear is the smallest footprint clearance",
        "over all runs.",
        "",
        "## Summary per controller (all runs)",
        "",
        *summary_table(summary),
        "",
    ]
    lines += steering_section(results, "all runs")
    for (suite, noise), group in groups(results).items():
        title = f"{suite}, sonar noise {noise}"
        lines += [f"## Summary per controller: {title}", "", *summary_table(summarise(group)), ""]
        lines += steering_section(group, title)
    lines += _barn_section(worlds, results, plots)

    fig_map = load_map(opts.maps_dir / f"{opts.figure_map}.json")
    runs = [
        _recorded(fig_map, robot, partial(make_navigator, c, robot), opts) for c in opts.controllers
    ]
    lines += _figure_section(
        f"Controllers on {fig_map.name} (thesis figs. 3.35-3.44)",
        fig_map,
        runs,
        list(opts.controllers),
        "controllers",
        plots,
        robot,
        series=True,
    )
    bbfh_p = load_bbfh_params()
    vfh_p = load_vfh_params()
    window_runs: list[EpisodeResult] = []
    labels: list[str] = []
    for cells in opts.windows:
        bp = replace(bbfh_p, grid=replace(bbfh_p.grid, active_cells=cells))
        vp = replace(vfh_p, grid=replace(vfh_p.grid, active_cells=cells))
        window_runs.append(_recorded(fig_map, robot, partial(VFHNavigator, robot, vp), opts))
        window_runs.append(_recorded(fig_map, robot, partial(BBFHNavigator, robot, bp), opts))
        labels += [f"vfh {cells}x{cells}", f"bbfh {cells}x{cells}"]
    lines += _figure_section(
        "VFH vs BBFH by active window (thesis figs. 3.45-3.46)",
        fig_map,
        window_runs,
        labels,
        "windows",
        plots,
        robot,
        series=False,
    )
    narrow = load_map(opts.maps_dir / f"{opts.narrow_map}.json")
    narrow_runs = [
        _recorded(narrow, robot, partial(make_navigator, c, robot), opts) for c in opts.controllers
    ]
    lines += _figure_section(
        f"Narrow passages ({narrow.name}, thesis figs. 3.47-3.48)",
        narrow,
        narrow_runs,
        list(opts.controllers),
        "narrow",
        plots,
        robot,
        series=False,
    )
    noisy_runs = [
        _recorded(fig_map, robot, partial(make_navigator, c, robot), opts, "thesis")
        for c in opts.controllers
    ]
    lines += _figure_section(
        f"Noisy sonars, x N(1, 0.5^2) per reading ({fig_map.name}, thesis figs. 3.49-3.50)",
        fig_map,
        noisy_runs,
        list(opts.controllers),
        "noisy",
        plots,
        robot,
        series=False,
    )
    out = out_dir / "benchmarks.md"
    write_atomic(out, "\n".join(lines).rstrip() + "\n")
    return out
