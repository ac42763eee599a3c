from __future__ import annotations

import json
from pathlib import Path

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


def test_bench_server_watches_a_replay_at_ten_times_real_time(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    recording = tmp_path / "run.mcap"
    main(["run", "--map", "cluttered", "--record", str(recording), "--max-time", "8", "--json"])
    capsys.readouterr()
    code = main(
        ["bench-server", "--replay", str(recording), "--viewers", "3", "--seconds", "4", "--json"]
    )
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["replay"] == {"file": "run.mcap", "speed": 10.0}
    assert 0.0 <= out["latency_ms"]["p50"] <= out["latency_ms"]["p99"] < 1000.0
    # 100 cycles a second of recording time at 10x, capped by the viewers' 20 Hz.
    assert 10.0 < out["deltas_per_s_per_viewer"] <= 21.0


def test_bench_server_says_which_replay_it_cannot_read(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert main(["bench-server", "--replay", str(tmp_path / "none.mcap")]) == 2
    err = capsys.readouterr().err
    assert "--replay" in err and "no such file" in err and "nfnav run --record" in err
