"""The fuzz bench command: seeded, every target counted, nothing crashes at a small size."""

from __future__ import annotations

import json

import pytest

from core.bench.fuzz_bench import CODECS, TARGETS, fuzz_bench, main


def test_a_small_run_counts_every_input_and_finds_no_crash() -> None:
    result = fuzz_bench(inputs=40, seed=1)
    assert set(result["targets"]) == set(TARGETS)
    for name, counts in result["targets"].items():
        assert counts["inputs"] == 40
        assert counts["crashes"] == 0, (name, counts["crash_examples"])
        assert counts["format_errors"] + counts["ok"] == 40
        if name in CODECS:
            assert counts["resynced"] == 40
        else:
            assert counts["resynced"] is None and counts["ok"] > 0 and counts["format_errors"] > 0
    again = fuzz_bench(inputs=40, seed=1, targets=["aria", "hub_garbage"])
    for name in ("aria", "hub_garbage"):  # the same seed, the same inputs
        assert again["targets"][name]["ok"] == result["targets"][name]["ok"]


def test_the_command_prints_one_json_object(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--inputs", "10", "--targets", "json,arcos_random", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["inputs_per_target"] == 10 and set(out["targets"]) == {"json", "arcos_random"}
    assert main(["--targets", "nope"]) == 2
    assert "unknown targets" in capsys.readouterr().err
