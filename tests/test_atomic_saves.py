"""Nothing lost: saves are atomic, even when the saving process is killed mid-write.

:func:`core.atomic.write_atomic` is checked directly (replace, modes, failure leaves the
target and no temporary file), then with SIGKILL: a helper process imports the savers once
and forks a child per round that saves, in a loop, alternately a large and a small version
of a map (``save_map_json``), a stored map (``MapStore.put``), a parameter version
(``ParamsStore.save``) and a calibration (``save_calibration``). The test kills the child at
a seeded random moment, 20 times, and after each kill every file must load and equal one of
the two versions: never a torn file.
"""

from __future__ import annotations

import os
import random
import signal
import stat
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from core.atomic import remove_stray_temp_files, stray_temp_files, write_atomic
from core.loc.calibration import HardIronCalibration
from core.maps import Bounds, Map, load_map_json, rectangle, save_map_json
from core.robot_calibration import load_calibration, save_calibration
from server.maps_store import MapStore
from server.params_store import ControllerParams, ParamsSnapshot, ParamsStore

ROOT = Path(__file__).resolve().parents[1]


def test_write_atomic_replaces_the_file_and_keeps_its_mode(tmp_path: Path) -> None:
    target = tmp_path / "f.json"
    write_atomic(target, "first\n")
    assert target.read_text() == "first\n"
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~_umask()
    target.chmod(0o600)
    write_atomic(target, b"\x00second")
    assert target.read_bytes() == b"\x00second"
    assert stat.S_IMODE(target.stat().st_mode) == 0o600
    assert stray_temp_files(tmp_path) == []


def test_a_failed_write_leaves_the_target_and_no_temporary_file(tmp_path: Path) -> None:
    target = tmp_path / "taken"
    target.mkdir()  # os.replace cannot put a file over a folder
    (target / "inside").write_text("keep")
    with pytest.raises(OSError):
        write_atomic(target, "new")
    assert (target / "inside").read_text() == "keep"
    assert stray_temp_files(tmp_path) == []
    with pytest.raises(FileNotFoundError):
        write_atomic(tmp_path / "no-such-folder" / "f", "x")


def test_stray_temp_files_older_than_the_age_are_removed(tmp_path: Path) -> None:
    """Only this module's names (".<target>.<8 of tempfile's characters>.tmp") and only old
    ones: a younger file may be a writer's, busy right now."""
    old_s = time.time() - 120.0
    leftovers = [tmp_path / ".params.json.k2_x9qaz.tmp", tmp_path / ".a b.json.abcdefgh.tmp"]
    fresh = tmp_path / ".maze.json.0123abcd.tmp"
    others = [
        tmp_path / ".notes.tmp",  # not this module's naming
        tmp_path / "maze.json.abcdefgh.tmp",  # no leading dot
        tmp_path / ".maze.json.ABCDEFGH.tmp",  # tempfile's names are lower case
        tmp_path / "maze.json",
    ]
    for path in (*leftovers, fresh, *others):
        path.write_text("x")
        if path is not fresh:
            os.utime(path, (old_s, old_s))
    (tmp_path / ".dir.abcdefgh.tmp").mkdir()  # a folder is never removed
    assert stray_temp_files(tmp_path) == sorted([*leftovers, fresh])
    assert sorted(remove_stray_temp_files(tmp_path, min_age_s=60.0)) == sorted(leftovers)
    assert stray_temp_files(tmp_path) == [fresh]
    assert all(p.exists() for p in others) and (tmp_path / ".dir.abcdefgh.tmp").is_dir()
    assert remove_stray_temp_files(tmp_path / "missing", min_age_s=60.0) == []
    # A real writer's temporary file matches the naming.
    target = tmp_path / "real.json"
    write_atomic(target, "x")
    assert stray_temp_files(tmp_path) == [fresh]


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


# ----------------------------------------------------------------------------- SIGKILL

# The helper: imports once, then forks one saving child per "fork" line on stdin.
_HELPER = textwrap.dedent(
    """
    import os, sys
    sys.path.insert(0, sys.argv[2])
    from pathlib import Path
    from tests.test_atomic_saves import savers
    folder = Path(sys.argv[1])
    saving = savers(folder)
    print("ready", flush=True)
    for line in sys.stdin:
        command, _, arg = line.strip().partition(" ")
        if command == "fork":
            pid = os.fork()
            if pid == 0:
                try:
                    i = 0
                    while True:
                        for save in saving:
                            save(i % 2)
                        i += 1
                finally:
                    os._exit(3)
            print(pid, flush=True)
        elif command == "reap":
            _, status = os.waitpid(int(arg), 0)
            print(os.WTERMSIG(status) if os.WIFSIGNALED(status) else -1, flush=True)
        else:
            break
    """
)


_BIG = 4_000_000  # characters: most of a save's time goes into writing the file


def _map(variant: int) -> Map:
    """Variant 0 is large (a 4 MB description, 200 obstacles), variant 1 small."""
    n = 200 if variant == 0 else 1
    boxes = tuple(rectangle(0.1 * (k % 60), 0.1 * (k // 60), 0.1 * (k % 60) + 0.05,
                            0.1 * (k // 60) + 0.05, id=f"b{k}") for k in range(n))  # fmt: skip
    text = "d" * _BIG if variant == 0 else "small"
    return Map(f"v{variant}", Bounds(-1.0, -1.0, 8.0, 8.0), boxes, description=text)


def _snapshot(variant: int) -> ParamsSnapshot:
    nav: dict[str, float | int | str | bool] = {f"gain_{k}": float(k) for k in range(200)}
    nav["comment_text"] = "p" * _BIG if variant == 0 else "small"
    return ParamsSnapshot(
        version=10 + variant,
        sim_noise="none" if variant else "thesis",
        localiser_noises={"position.q_diag": [0.1 * variant, 0.2, 0.3]},
        controllers={"bbfh": ControllerParams(nav, None)},
        saved_unix_s=1.0,
    )


def _calibration(variant: int) -> HardIronCalibration:
    return HardIronCalibration((1.5 + variant, -2.0, 0.0), 40.0 + variant, 0.5, 100 + variant)


def savers(folder: Path) -> list[Callable[[int], None]]:
    """The four savers of the SIGKILL test, each ``save(variant)``."""
    maps = [_map(0), _map(1)]
    snapshots = [_snapshot(0), _snapshot(1)]
    calibrations = [_calibration(0), _calibration(1)]
    store = MapStore(folder / "builtin", folder / "maps")
    params = ParamsStore(folder / "data")
    return [
        lambda v: save_map_json(maps[v], folder / "direct.json"),
        lambda v: store.put("stored", maps[v], create=False),
        lambda v: params.save(snapshots[v]),
        lambda v: save_calibration(calibrations[v], folder / "cal.json"),
    ]


def _check_files(folder: Path) -> None:
    maps = [_map(0), _map(1)]
    assert load_map_json(folder / "direct.json") in maps
    store = MapStore(folder / "builtin", folder / "maps")
    assert store.names() == [("stored", False)]  # temporary files are not maps
    assert store.get("stored")[0] in maps
    assert ParamsStore(folder / "data").load() in (_snapshot(0), _snapshot(1))
    assert load_calibration(folder / "cal.json") in (_calibration(0), _calibration(1))


def test_files_survive_sigkill_in_the_middle_of_saves(
    tmp_path: Path, record_property: Callable[[str, object], None]
) -> None:
    (tmp_path / "builtin").mkdir()
    for save in savers(tmp_path):
        save(0)  # the old versions exist before the first kill
    _check_files(tmp_path)
    rng = random.Random(20240611)
    interrupted = 0
    with subprocess.Popen(
        [sys.executable, "-c", _HELPER, str(tmp_path), str(ROOT)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    ) as helper:
        assert helper.stdin is not None and helper.stdout is not None
        assert helper.stdout.readline().strip() == "ready"
        for _ in range(20):
            seen = set(_strays(tmp_path))
            helper.stdin.write("fork\n")
            helper.stdin.flush()
            pid = int(helper.stdout.readline())
            time.sleep(rng.uniform(0.05, 0.6))
            os.kill(pid, signal.SIGKILL)
            helper.stdin.write(f"reap {pid}\n")
            helper.stdin.flush()
            assert int(helper.stdout.readline()) == signal.SIGKILL, "the saver died by itself"
            interrupted += bool(set(_strays(tmp_path)) - seen)
            _check_files(tmp_path)
        helper.stdin.write("quit\n")
        helper.stdin.flush()
    # Kills that landed mid-write (the saver left its temporary file, never a torn target):
    # a few of the 20, depending on the machine's speed (in the junit report).
    record_property("interrupted_writes", interrupted)


def _strays(folder: Path) -> list[Path]:
    return [p for sub in ("", "maps", "data") for p in stray_temp_files(folder / sub)]
