"""The shipped data sets are found in a plain clone, and a wrong NFNAV_DATA is a clear error."""

from pathlib import Path

import pytest

from cli.main import main
from core.datasets import DATA_SETS, data_dir


def test_every_shipped_set_is_in_the_project_with_its_readme() -> None:
    root = data_dir()
    assert (root / "README.md").is_file()
    for name in DATA_SETS:
        folder = data_dir(name)
        assert folder == root / name and (folder / "README.md").is_file()
    assert (data_dir("barn") / "index.csv").is_file()
    assert (data_dir("worlds") / "scenarios.json").is_file()
    assert sorted(p.name for p in data_dir("broad").glob("*.mat")) == [
        "02_undisturbed_slow_rotation_B.mat",
        "10_undisturbed_slow_translation_A.mat",
        "29_disturbed_stationary_magnet_B.mat",
    ]


def test_nfnav_data_points_elsewhere_and_says_so_when_wrong(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "barn").mkdir()
    monkeypatch.setenv("NFNAV_DATA", str(tmp_path))
    assert data_dir("barn") == tmp_path / "barn"
    with pytest.raises(FileNotFoundError, match="NFNAV_DATA"):
        data_dir("broad")
    with pytest.raises(ValueError, match="choose one of barn, broad, worlds"):
        data_dir("lidar")
    assert main(["bench", "--worlds", "barn"]) == 2
    assert "index.csv" in capsys.readouterr().err
