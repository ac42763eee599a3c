"""Markdown tables of the benchmark report: per-controller summaries and paired ratios."""

from __future__ import annotations

import math
from collections.abc import Sequence

from core.bench.episode import EpisodeResult

__all__ = ["groups", "run_key", "steering_section", "summary_table", "table"]

_SUMMARY_COLUMNS = (
    ("runs", "runs"),
    ("success_rate", "success"),
    ("collision_rate", "collision"),
    ("timeout_rate", "timeout"),
    ("spl", "SPL"),
    ("steer_variation_rad", "steer var (rad)"),
    ("control_power", "power (s)"),
    ("step_time_us_median", "step (us)"),
    ("min_clearance_m", "min clear (m)"),
    ("barn_score", "BARN score"),
)


def _fmt(value: object) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.3f}" if math.isfinite(value) else "–"
    return str(value)


def table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(v) for v in row) + " |" for row in rows]
    return lines


def summary_table(summary: dict[str, object]) -> list[str]:
    rows = [
        [name, *(entry.get(key) for key, _ in _SUMMARY_COLUMNS)]
        for name, entry in summary.items()
        if isinstance(entry, dict)
    ]
    return table(["controller", *(h for _, h in _SUMMARY_COLUMNS)], rows)


def groups(results: Sequence[EpisodeResult]) -> dict[tuple[str, str], list[EpisodeResult]]:
    """Runs by suite (BARN or the other maps) and noise model, when there is more than one."""
    out: dict[tuple[str, str], list[EpisodeResult]] = {}
    for r in results:
        suite = "BARN" if r.barn_score is not None else "maps"
        out.setdefault((suite, r.noise), []).append(r)
    return dict(sorted(out.items())) if len(out) > 1 else {}


RunKey = tuple[str, str, str, str, str, int, str, str]


def run_key(r: EpisodeResult) -> RunKey:
    """The run a controller is paired on: same scenario, robot, noise, seed and planner."""
    return (r.map, r.start, r.goal, r.robot, r.noise, r.seed, r.planner, r.sensors)


def steering_section(
    results: Sequence[EpisodeResult], title: str, reference: str = "vfh"
) -> list[str]:
    """Each controller's steering variation over the reference's on the same runs."""
    ref = {run_key(r): r for r in results if r.controller == reference}
    if not ref:
        return []
    rows: list[list[object]] = []
    for name in sorted({r.label for r in results if r.controller != reference}):
        mine = [r for r in results if r.label == name and run_key(r) in ref]
        both_ok = [r for r in mine if r.success and ref[run_key(r)].success]
        rows.append(
            [
                name,
                len(mine),
                _ratio(mine, ref),
                len(both_ok),
                _ratio(both_ok, ref),
            ]
        )
    return [
        f"### Steering variation relative to {reference} on the same runs ({title})",
        "",
        "Sum of the controller's steering variation over the sum of "
        f"{reference}'s on the same (map, start, goal, robot, noise, seed, planner).",
        "",
        *table(
            ["controller", "paired runs", "ratio", "both reached", "ratio (both reached)"], rows
        ),
        "",
    ]


def _ratio(mine: Sequence[EpisodeResult], ref: dict[RunKey, EpisodeResult]) -> float | None:
    den = sum(ref[run_key(r)].steer_variation_rad for r in mine)
    return sum(r.steer_variation_rad for r in mine) / den if den > 0 else None
