"""The wheel is the product: built, installed into a fresh environment outside the checkout,
it runs an episode and serves the console page from any folder.

The wheel is built from this source tree (the web app must be built: ``make test`` builds
it first) and installed without its dependencies into a new virtual environment; the
dependencies come from this environment's site-packages through PYTHONPATH, which (unlike a
site directory) does not run this environment's editable-install hook, so ``core`` and
``server`` can only come from the installed wheel. Nothing runs in the checkout's folder.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import time
import urllib.request
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    if not (ROOT / "server" / "web_dist" / "index.html").is_file():
        pytest.fail("the web app is not built: run `make web` (make test does it first)")
    tmp = tmp_path_factory.mktemp("wheel")
    dist = tmp / "dist"
    # A copy of the source tree: setuptools builds in the tree's build/, which two test
    # workers building at once (or a stale earlier build) would share.
    source = tmp / "source"
    skip = shutil.ignore_patterns(
        ".git", ".venv", "node_modules", "build", "dist", "*.egg-info", "__pycache__",
        ".hypothesis", ".mypy_cache", ".ruff_cache", ".pytest_cache", "web", "tests",
    )  # fmt: skip
    shutil.copytree(ROOT, source, symlinks=True, ignore=skip)
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(source), "--no-deps", "--no-build-isolation",
         "-q", "-w", str(dist)],
        check=True, cwd=tmp,
    )  # fmt: skip
    (wheel,) = dist.glob("nfnav-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "core/maps/builtin/cluttered.json" in names
    assert "server/web_dist/index.html" in names
    assert "server/web_dist/phone.html" in names  # the phone-as-IMU page (docs/phone.md)
    for shipped in ("README.md", "barn/index.csv", "worlds/scenarios.json", "broad/trials.json"):
        assert f"core/data/{shipped}" in names
    env_dir = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env_dir)], check=True)
    python = env_dir / "bin" / "python"
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "-q",
         str(wheel)],
        check=True, cwd=tmp,
    )  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NFNAV_DATA")}
    env["PYTHONPATH"] = sysconfig.get_paths()["purelib"]
    return env_dir, env


def test_the_installed_wheel_runs_an_episode_from_another_folder(
    installed: tuple[Path, dict[str, str]], tmp_path: Path
) -> None:
    env_dir, env = installed
    nfnav = env_dir / "bin" / "nfnav"
    where = subprocess.run(
        [str(env_dir / "bin" / "python"), "-c", "import core, server; print(core.__file__)"],
        capture_output=True, text=True, check=True, cwd=tmp_path, env=env,
    )  # fmt: skip
    assert str(env_dir) in where.stdout and str(ROOT) not in where.stdout
    run = subprocess.run(
        [str(nfnav), "run", "--map", "cluttered", "--json"],
        capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)
    assert result["success"] and result["map"] == "cluttered" and result["planner"] == "map"


def test_the_installed_wheel_serves_the_console_page(
    installed: tuple[Path, dict[str, str]], tmp_path: Path
) -> None:
    env_dir, env = installed
    log = (tmp_path / "serve.err").open("w")
    with subprocess.Popen(
        [str(env_dir / "bin" / "nfnav"), "serve", "--port", "0", "--no-3d", "--token", "t"],
        stdout=subprocess.PIPE, stderr=log, text=True, cwd=tmp_path, env=env,
    ) as proc:  # fmt: skip
        try:
            assert proc.stdout is not None
            line = proc.stdout.readline()
            assert line.startswith("nfnav console: http://"), (tmp_path / "serve.err").read_text()
            url = line.split()[2].split("?")[0]
            deadline = time.monotonic() + 60.0
            while True:
                try:
                    with urllib.request.urlopen(url, timeout=5) as page:
                        body = page.read().decode()
                    break
                except OSError:
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.2)
            assert "<html" in body.lower() and "script" in body
            assert "not built" not in (tmp_path / "serve.err").read_text()
        finally:
            proc.terminate()
            proc.wait(timeout=30)
    log.close()


def test_the_installed_wheel_carries_its_data_sets(
    installed: tuple[Path, dict[str, str]], tmp_path: Path
) -> None:
    env_dir, env = installed
    probe = (
        "import json\n"
        "from core.bench.barn import default_barn_dir, load_barn\n"
        "from core.datasets import data_dir\n"
        "from core.maps.scenarios import load_real_scenarios\n"
        "print(json.dumps({'root': str(data_dir()), 'barn': len(load_barn(default_barn_dir())),\n"
        "    'scenarios': len(load_real_scenarios(data_dir()))}))\n"
    )
    out = subprocess.run(
        [str(env_dir / "bin" / "python"), "-c", probe],
        capture_output=True, text=True, cwd=tmp_path, env=env, timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    found = json.loads(out.stdout)
    assert found["root"].startswith(str(env_dir)), found
    assert found["barn"] == 25 and found["scenarios"] >= 7, found
