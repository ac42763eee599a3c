"""A 30 s soak (``bench-server --soak`` shortened): one controller running goals with teleop
bursts and map edits, 20 viewers of which 4 read slowly and 4 reconnect. The numbers must be
sane and complete; the targets (jitter, latency, memory over 600 s) live in the benchmark."""

from __future__ import annotations

import math

import pytest

from server.soak import SoakParams, run_soak

pytestmark = pytest.mark.slow


def test_a_short_soak_counts_no_errors_and_measures_everything() -> None:
    params = SoakParams(
        viewers=20, seconds=30.0, reconnect_every_s=8.0, teleop_every_s=10.0, edit_every_s=4.0
    )
    r = run_soak(params)
    assert r["errors"] == 0, r["error_samples"]
    assert r["dropped_viewers"] == 0
    assert r["reconnects"] >= 4  # each of the 4 reconnecting viewers at least once
    assert r["http_requests"] > 50  # the controller kept working: polls, teleop, edits
    assert r["deltas_measured"] > 100
    jitter, latency = r["loop_jitter_ms"], r["latency_ms"]
    busy, end_jitter = r["cycle_ms"], r["cycle_end_jitter_ms"]
    assert all(isinstance(d, dict) for d in (jitter, latency, busy, end_jitter))
    assert r["cycles"] > 100  # the loop ran at its rate for most of the 30 s
    for value in (*jitter.values(), *latency.values(), *busy.values(), *end_jitter.values()):
        assert isinstance(value, float) and math.isfinite(value) and value >= 0.0
    for d in (jitter, busy, end_jitter):
        assert d["p50"] <= d["p99"] <= d["max"]
    assert busy["p50"] > 0.0  # a cycle takes time: the timing is the cycle's own
    assert latency["p50"] <= latency["p99"]
    assert isinstance(r["rss_growth_mb"], float) and r["rss_growth_mb"] < 200.0


def test_soak_parameters_are_checked_with_a_reason() -> None:
    with pytest.raises(ValueError, match="must exceed the warm-up"):
        SoakParams(seconds=3.0).check()
    with pytest.raises(ValueError, match="must not exceed 1"):
        SoakParams(slow_share=0.7, reconnect_share=0.5).check()
