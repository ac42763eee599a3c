"""The benchmark's worlds are what it says, and a short run reports sane numbers."""

from __future__ import annotations

import pytest

from core.sim.benchmark import cell_world, clutter_world, main, run_benchmark


def test_benchmark_worlds_have_the_advertised_size() -> None:
    assert len(clutter_world().obstacles) == 50
    assert 2500 <= len(cell_world().obstacles) <= 3500


def test_short_benchmark_run_reports_every_world_and_config() -> None:
    results = run_benchmark(cycles=5)
    assert {r.world for r in results} == {"clutter-50", "cells-3000"}
    assert len(results) == 8
    assert all(r.step_us > 0.0 and r.sense_us > 0.0 for r in results)
    assert all(r.cycle_us == r.step_us + r.sense_us for r in results)


def test_benchmark_command_line_prints_a_table(capsys: pytest.CaptureFixture[str]) -> None:
    main(["--cycles", "2"])
    out = capsys.readouterr().out
    assert "cycle us" in out and "cells-3000" in out
