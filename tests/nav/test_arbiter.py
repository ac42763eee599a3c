"""The arbiter reproduces table 3.1 cell by cell at the membership peaks."""

import json

import pytest

from core.nav.behaviours import (
    GOAL_SEEKING,
    OBSTACLE_AVOIDANCE,
    WALL_FOLLOWING_LEFT,
    WALL_FOLLOWING_RIGHT,
    Behaviours,
)
from core.nav.params import PARAMS_DIR, load_bbfh_params
from core.nav.sectors import SectorForces

# Table 3.1 as printed: rows West x East, columns heading error x North.
TABLE = """
GS GS OA GS GS OA GS GS OA
GS GS OA GS OA OA WF WF OA
GS GS OA GS WF OA WF WF OA
WF WF OA GS OA OA GS GS OA
WF WF OA GS OA OA WF WF OA
WF WF OA GS WF OA WF WF OA
WF WF OA GS WF OA GS GS OA
WF WF OA GS WF OA WF WF OA
WF OA OA GS OA OA WF OA OA
"""
ROWS = [(w, e) for w in ("PEO", "REO", "GRO") for e in ("PEE", "REE", "GRE")]
COLS = [(h, n) for h in ("DAH", "DCE", "DHO") for n in ("PEN", "REN", "GRN")]


def _peaks() -> dict[str, dict[str, float]]:
    data = json.loads((PARAMS_DIR / "arbiter.json").read_text())
    out: dict[str, dict[str, float]] = {}
    for inp in data["inputs"]:
        terms = {}
        for t in inp["terms"]:
            c, a = t["params"][:2]
            terms[t["label"]] = c if t["kind"] == "gaussian" else c + 3.0 * a
        out[inp["name"]] = terms
    return out


@pytest.fixture(scope="module")
def behaviours() -> Behaviours:
    return Behaviours(load_bbfh_params().behaviour_files)


def _cells():
    grid = [line.split() for line in TABLE.strip().splitlines()]
    for r, (w, e) in enumerate(ROWS):
        for c, (h, n) in enumerate(COLS):
            yield r, c, w, e, h, n, grid[r][c]


@pytest.mark.parametrize("decision", ["argmax", "round"])
def test_table_3_1_cell_by_cell(behaviours, decision):
    peaks = _peaks()
    rank = {"PEO": 0, "REO": 1, "GRO": 2, "PEE": 0, "REE": 1, "GRE": 2}
    mismatches = []
    for r, c, w, e, h, n, cell in _cells():
        forces = SectorForces(
            north=peaks["north_force"][n],
            west=peaks["west_force"][w],
            east=peaks["east_force"][e],
            north_west=0.0,
            north_east=0.0,
            west_north=0.0,
            east_north=0.0,
        )
        mode, _ = behaviours.arbitrate(forces, peaks["heading_error_deg"][h], decision)
        if cell == "GS":
            expected = {GOAL_SEEKING}
        elif cell == "OA":
            expected = {OBSTACLE_AVOIDANCE}
        elif h == "DAH":
            expected = {WALL_FOLLOWING_LEFT}
        elif h == "DHO":
            expected = {WALL_FOLLOWING_RIGHT}
        else:
            expected = {WALL_FOLLOWING_LEFT if rank[w] > rank[e] else WALL_FOLLOWING_RIGHT}
        if mode not in expected:
            mismatches.append((r + 1, c + 1, cell, mode))
    assert mismatches == []


def test_rule_60_is_the_worked_case(behaviours):
    rule = next(r for r in behaviours.arbiter.rules if r.label == "R60")
    names = [v.name for v in behaviours.arbiter.inputs]
    terms = {
        names[i]: behaviours.arbiter.inputs[i].terms[idx][0]
        for i, idx in enumerate(rule.antecedent)
        if idx is not None
    }
    assert terms == {
        "north_force": "PEN",
        "west_force": "REO",
        "east_force": "GRE",
        "heading_error_deg": "DHO",
    }
    assert rule.consequent == (float(WALL_FOLLOWING_RIGHT),)


def test_arbiter_has_81_rules_over_every_combination(behaviours):
    net = behaviours.arbiter
    assert net.n_rules == 81
    assert len({r.antecedent for r in net.rules}) == 81
