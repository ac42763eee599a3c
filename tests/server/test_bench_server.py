from __future__ import annotations

import json

import pytest

from cli.main import main


def test_bench_server_reports_latency_and_traffic(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["bench-server", "--viewers", "3", "--seconds", "3.5", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert set(out) >= {"latency_ms", "bytes_per_s_per_viewer", "grid_bytes_per_s_per_viewer"}
    assert 0.0 <= out["latency_ms"]["p50"] <= out["latency_ms"]["p99"] < 1000.0
    assert out["bytes_per_s_per_viewer"] > out["grid_bytes_per_s_per_viewer"] >= 0.0
    # A real-time 10 Hz loop: every viewer sees about ten states a second.
    assert 6.0 <= out["deltas_per_s_per_viewer"] <= 12.0


def test_bench_server_rejects_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench-server", "--viewers", "0"]) == 2
    assert "--viewers" in capsys.readouterr().err


def test_bench_server_soak_rejects_bad_input_with_the_reason(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["bench-server", "--soak", "--seconds", "2", "--json"]) == 2
    assert "must exceed the warm-up" in capsys.readouterr().err
    assert main(["bench-server", "--soak", "--viewers", "0"]) == 2
    assert "viewers must be at least 1" in capsys.readouterr().err
