"""``--soft-iron`` on ``run`` and the planted magnetometer of ``emulate``: refusals name the
flag and the fix."""

from __future__ import annotations

import pytest

from cli.main import main


def test_soft_iron_needs_a_hub(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["run", "--backend", "p3at", "--port", "loop://", "--goal", "1,0"]
    assert main([*args, "--soft-iron", "1,0,0,1"]) == 2
    assert "--hub" in capsys.readouterr().err


def test_a_malformed_soft_iron_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["run", "--backend", "p3at", "--port", "loop://", "--hub", "loop://", "--goal", "1,0"]
    assert main([*args, "--soft-iron", "1,0,1"]) == 2
    err = capsys.readouterr().err
    assert "--soft-iron" in err and "give 4" in err


def test_soft_iron_is_for_the_robot(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--map", "u_trap", "--soft-iron", "1,0,0,1"]) == 2
    assert "add --backend p3at" in capsys.readouterr().err


def test_emulate_refuses_a_bad_planted_magnetometer(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["emulate", "hub", "--map", "u_trap", "--mag-soft-iron", "1,2,3"]) == 2
    assert "--mag-soft-iron" in capsys.readouterr().err
    assert main(["emulate", "hub", "--map", "u_trap", "--mag-hard-iron", "1,2"]) == 2
    assert "--mag-hard-iron" in capsys.readouterr().err
