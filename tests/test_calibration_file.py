"""A hard-iron calibration saved to a file (atomically) reads back, and a bad file says why."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from core.loc.calibration import HardIronCalibration
from core.loc.errors import CalibrationError
from core.robot_calibration import calibration_to_dict, load_calibration, save_calibration


def test_a_saved_calibration_reads_back_as_printed(tmp_path: Path) -> None:
    cal = HardIronCalibration((12.34567, -3.2, 0.0), 41.25, 0.75, 230)
    path = tmp_path / "hub.json"
    save_calibration(cal, path)
    data = json.loads(path.read_text())
    assert (
        data
        == calibration_to_dict(cal)
        == {
            "hard_iron_ut": [12.3457, -3.2, 0.0],
            "horizontal_field_ut": 41.25,
            "rms_error_ut": 0.75,
            "samples": 230,
        }
    )
    back = load_calibration(path)
    assert back.offset_ut == (12.3457, -3.2, 0.0) and back.n_samples == 230


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("{", "not a JSON calibration file"),
        ("[1, 2]", "must be a JSON object"),
        ('{"hard_iron_ut": [1, 2, 3]}', "missing horizontal_field_ut"),
        (
            '{"hard_iron_ut": [1, 2], "horizontal_field_ut": 1, "rms_error_ut": 1, "samples": 1}',
            "hard_iron_ut must be [x, y, z]",
        ),
        (
            '{"hard_iron_ut": [1, 2, NaN], "horizontal_field_ut": 1, "rms_error_ut": 1,'
            ' "samples": 1}',
            "hard_iron_ut[2]: must be a finite number",
        ),
        (
            '{"hard_iron_ut": [1, 2, 3], "horizontal_field_ut": 1, "rms_error_ut": 1,'
            ' "samples": -4}',
            "samples must be a count",
        ),
    ],
)
def test_a_bad_calibration_file_names_the_problem(tmp_path: Path, text: str, words: str) -> None:
    path = tmp_path / "hub.json"
    path.write_text(text)
    with pytest.raises(CalibrationError, match=words.replace("[", r"\[").replace("]", r"\]")):
        load_calibration(path)
