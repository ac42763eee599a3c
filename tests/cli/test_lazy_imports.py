"""``nfnav --help`` stays fast: building the parser loads no algorithm, simulator or web stack.

Each command module imports only light things at its top level and its handler imports the
rest; the help texts still list the names (robots, controllers, scenarios, filters) from
light modules the heavy ones use too. The child process starts clean, so nothing this test
process has imported hides a regression.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import pytest

from cli.main import build_parser
from core.bench.names import LOC_SCENARIOS, ORIENT_FILTERS
from core.nav.registry import controller_names
from core.robots import robot_names

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("numba", "scipy", "viser", "filterpy", "fastapi", "matplotlib", "pymunk")

_CHILD = """
import contextlib, io, json, sys
from cli.main import build_parser
argv = json.loads(sys.argv[1])
with contextlib.redirect_stdout(io.StringIO()):
    try:
        build_parser().parse_args([*argv, "--help"])
    except SystemExit:
        pass
heavy = json.loads(sys.argv[2])
print(json.dumps(sorted({m.split(".")[0] for m in sys.modules} & set(heavy))))
"""


def _command_paths(parser: argparse.ArgumentParser) -> list[list[str]]:
    """Every command and sub-command of ``parser`` ([] is the top level)."""
    paths: list[list[str]] = [[]]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                paths += [[name, *p] for p in _command_paths(sub)]
    return paths


COMMAND_PATHS = _command_paths(build_parser())


def test_every_command_is_covered() -> None:
    names = {p[0] for p in COMMAND_PATHS if p}
    expected = {"run", "bench", "serve", "bench-server", "loc-bench", "orient-bench"}
    assert names >= expected | {"emulate", "calibrate", "export", "train", "bench-learn"}
    assert ["emulate", "p3at"] in COMMAND_PATHS and ["emulate", "hub"] in COMMAND_PATHS


@pytest.mark.parametrize("argv", COMMAND_PATHS, ids=lambda p: " ".join(p) or "nfnav")
def test_help_loads_no_heavy_module(argv: list[str]) -> None:
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, json.dumps(argv), json.dumps(HEAVY)],
        capture_output=True, text=True, cwd=ROOT, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    loaded = json.loads(proc.stdout.splitlines()[-1])
    assert loaded == [], f"nfnav {' '.join(argv)} --help imported {loaded}"


def _help(
    argv: list[str], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> set[str]:
    monkeypatch.setenv("COLUMNS", "400")  # no wrapping: names stay whole words
    with pytest.raises(SystemExit):
        build_parser().parse_args([*argv, "--help"])
    return set(capsys.readouterr().out.replace(",", " ").split())


def test_help_lists_the_names(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    run_words = _help(["run"], monkeypatch, capsys)
    assert set(robot_names()) <= run_words
    assert set(controller_names()) <= run_words
    assert set(LOC_SCENARIOS) <= _help(["loc-bench"], monkeypatch, capsys)
    assert set(ORIENT_FILTERS) <= _help(["orient-bench"], monkeypatch, capsys)
