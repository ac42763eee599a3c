"""``nfnav run --record`` and ``nfnav export`` through the command line's entry point."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from cli.main import main
from core.record import channels as ch
from core.record import read_recording
from core.record.export import csv_name


def run_cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_run_record_then_export(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "run.mcap"
    code, out, err = run_cli(
        capsys, "run", "--map", "cluttered", "--record", str(f), "--max-time", "5", "--json"
    )
    assert code == 1, err  # 5 s do not reach the goal; the run itself worked
    result = json.loads(out)
    assert result["recording"]["path"] == str(f)
    assert result["recording"]["bytes"] == f.stat().st_size > 0
    assert result["recording"]["write_cycle_us"]["median"] > 0
    rec = read_recording(f)
    assert not rec.truncated
    assert len(rec.get(ch.POSE_TRUE)) == result["steps"] == 50
    assert rec.meta["controller"] == "bbfh" and rec.meta["map"] == "cluttered"
    assert rec.metadata["nfnav.result"]["steps"] == "50"
    assert rec.get(ch.EVENTS)[-1][1]["kind"] == "stop"

    csv_dir, plot_dir = tmp_path / "csv", tmp_path / "plots"
    code, out, err = run_cli(
        capsys, "export", str(f), "--csv", str(csv_dir), "--plot", str(plot_dir)
    )
    assert code == 0, err
    assert "complete" in out
    for topic, messages in rec.messages.items():
        with (csv_dir / csv_name(topic)).open(newline="") as fh:
            rows = list(csv.DictReader(fh))
        assert len(rows) == len(messages), topic
    assert (plot_dir / "trajectory.png").stat().st_size > 5_000


def test_export_of_a_cut_file_notes_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "run.mcap"
    assert run_cli(capsys, "run", "--map", "u_trap", "--record", str(f), "--max-time", "3")[0] == 1
    data = f.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    code, out, err = run_cli(capsys, "export", str(cut), "--csv", str(tmp_path / "c"))
    assert code == 0
    assert "last complete chunk" in err and "cut short" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["export", "missing.mcap", "--csv", "d"], "no such file"),
        (["export", "notes.mcap", "--csv", "d"], "not an MCAP file"),
        (["export", "notes.mcap"], "--csv DIR and/or --plot DIR"),
        (["run", "--record", "run.txt"], "ending in .mcap"),
        (["run", "--record", "nowhere/run.mcap", "--max-time", "1"], "does not exist"),
        (["run", "--backend", "p3at", "--port", "x", "--record", "r.mcap"], "simulator"),
    ],
)
def test_bad_input_says_what_to_change(
    args: list[str],
    message: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.mcap").write_text("not a recording")
    code, _, err = run_cli(capsys, *args)
    assert code == 2
    assert message in err
