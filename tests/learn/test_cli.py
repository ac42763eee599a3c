"""``nfnav run --demo-for --expert``, ``nfnav train`` and ``--behaviour-params`` end to end,
through the command line's entry point."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli.main import main
from core.fuzzy import load_network
from core.learn import FitReport
from core.nav.params import load_bbfh_params
from core.record import channels as ch
from core.record import read_recording

BEHAVIOUR = "wall_following_left"
#: in parallel_walls' corridor, the north wall on the left
START = "-4,-0.2,0"


def run_cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def tiny_demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("cli") / "demo.mcap"
    code = main(
        ["run", "--map", "parallel_walls", "--start", START, "--planner", "none", "--record",
         str(path), "--demo-for", BEHAVIOUR, "--expert", "--max-time", "8", "--json"]
    )  # fmt: skip
    assert code == 1  # the expert follows the wall, it does not reach the goal
    return path


def test_run_records_an_expert_demonstration(tiny_demo: Path) -> None:
    rec = read_recording(tiny_demo)
    assert rec.meta["demo_for"] == BEHAVIOUR and rec.meta["demo_driver"] == "expert"
    events = [m for _, m in rec.get(ch.EVENTS) if m["kind"] == "demo"]
    assert events == [
        {"timestamp": {"sec": 0, "nsec": 0}, "kind": "demo", "detail": BEHAVIOUR, "who": "expert"}
    ]
    states = [m for _, m in rec.get(ch.NAV_STATE)]
    assert len(states) == 80 and sum(s["overridden"] for s in states) >= 75
    assert len(rec.get(ch.BEHAVIOUR_INPUTS)) == 80


def test_train_end_to_end(
    tiny_demo: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "wf.json"
    code, text, err = run_cli(
        capsys, "train", "--demos", str(tiny_demo), "--behaviour", BEHAVIOUR, "--out", str(out),
        "--holdout", "0.25", "--epochs", "30",
    )  # fmt: skip
    assert code == 0, err
    assert "held-out" in text and "turn_deg" in text and str(out) in text
    learned = load_network(out)
    hand = load_network(load_bbfh_params().behaviour_files[BEHAVIOUR])
    assert [v.name for v in learned.inputs] == [v.name for v in hand.inputs]
    assert learned.version == hand.version + 1 and "nfnav train" in learned.comment
    code, text, err = run_cli(
        capsys, "train", "--demos", str(tiny_demo), "--behaviour", BEHAVIOUR, "--out", str(out),
        "--method", "lse", "--json",
    )  # fmt: skip
    assert code == 0, err
    doc = json.loads(text)
    assert doc["method"] == "lse" and doc["pairs"] >= 75 and doc["held_out_pairs"] > 0
    rmse = doc["rmse"]
    assert rmse["train"]["after"][0] < rmse["train"]["before"][0]
    assert doc["outputs"] == ["turn_deg"]
    # The file says how it was fitted: what the console shows beside the network.
    fit = FitReport.from_dict(json.loads(out.read_text())["fit"], ["turn_deg"])
    assert fit.method == "lse" and fit.pairs == doc["pairs"] and fit.demos == (tiny_demo.name,)
    assert fit.held_out_pairs == doc["held_out_pairs"] and fit.train_pairs == doc["train_pairs"]
    for part in ("train", "held_out"):
        for when in ("before", "after"):
            assert list(fit.rmse[part][when]) == pytest.approx(rmse[part][when], abs=1e-4)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--behaviour", "dance"], "--behaviour 'dance'"),
        (["--method", "magic"], "--method 'magic'"),
        (["--holdout", "1.5"], "--holdout 1.5"),
        (["--out", "nowhere/wf.json"], "does not exist"),
        (["--behaviour", "wall_following_right"], "is a demo for wall_following_left"),
    ],
)
def test_train_bad_input_says_what_to_change(
    args: list[str],
    message: str,
    tiny_demo: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    base = {"--behaviour": BEHAVIOUR, "--out": "wf.json"}
    flags = dict(zip(args[::2], args[1::2], strict=True))
    argv = ["train", "--demos", str(tiny_demo)]
    for key, value in {**base, **flags}.items():
        argv += [key, value]
    code, _, err = run_cli(capsys, *argv)
    assert code == 2 and message in err, err


def test_train_refuses_files_that_are_not_demonstrations(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    notes = tmp_path / "notes.mcap"
    notes.write_text("hello")
    code, _, err = run_cli(
        capsys, "train", "--demos", str(notes), "--behaviour", BEHAVIOUR, "--out",
        str(tmp_path / "x.json"),
    )  # fmt: skip
    assert code == 2 and "not an MCAP file" in err
    code, _, err = run_cli(
        capsys, "train", "--demos", str(tmp_path / "missing.mcap"), "--behaviour", BEHAVIOUR,
        "--out", str(tmp_path / "x.json"),
    )  # fmt: skip
    assert code == 2 and "no such file" in err
    nav_only = tmp_path / "nav.mcap"
    code, _, err = run_cli(
        capsys, "run", "--map", "parallel_walls", "--planner", "none", "--record",
        str(nav_only), "--demo-for", BEHAVIOUR, "--max-time", "1",
    )  # fmt: skip
    assert "the navigator drives this run" in err
    code, _, err = run_cli(
        capsys, "train", "--demos", str(nav_only), "--behaviour", BEHAVIOUR, "--out",
        str(tmp_path / "x.json"),
    )  # fmt: skip
    assert code == 2 and "the navigator drove every cycle" in err, err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--expert"], "give --demo-for NAME too"),
        (["--demo-for", BEHAVIOUR], "give --record FILE.mcap too"),
        (["--demo-for", "dance", "--record", "r.mcap"], "--demo-for 'dance'"),
        (["--demo-for", "goal_seeking_fr", "--record", "r.mcap", "--expert"], "no scripted"),
        (["--behaviour-params", "wall_following_left"], "expected NAME=FILE"),
        (["--behaviour-params", "dance=x.json"], "unknown network 'dance'"),
        (["--behaviour-params", "goal_seeking=missing.json"], "no such file"),
    ],
)
def test_run_bad_demo_and_params_input(
    args: list[str],
    message: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(capsys, "run", "--max-time", "1", *args)
    assert code == 2 and message in err, err
