"""Shared set-up for the emulator and client tests: a small open world and a device, in
this process or, through ``nfnav emulate``, in a child process of its own."""

from __future__ import annotations

import contextlib
import json
import math
import queue
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import pytest

from core.drivers.arcos import Command, Packet, PacketDecoder, encode_command
from core.drivers.emulator import EmulatorConfig, P3ATDevice
from core.maps import dumps_map
from core.maps.model import Bounds, Map, Obstacle
from core.types import Pose2D

# A 20 m x 20 m room with one box 2 m ahead of the start: sonar sees something, and the
# robot can drive a few metres without touching anything.
START = Pose2D(0.0, 0.0, 0.0)


def room() -> Map:
    return Map(
        name="room",
        bounds=Bounds(-10.0, -10.0, 10.0, 10.0),
        obstacles=(
            Obstacle(
                kind="polygon",
                points=((2.5, -0.5), (3.0, -0.5), (3.0, 0.5), (2.5, 0.5)),
                id="box",
            ),
        ),
    )


def device(**settings: object) -> P3ATDevice:
    return P3ATDevice(room(), START, EmulatorConfig(**settings))  # type: ignore[arg-type]


class VirtualPeer:
    """Drive a :class:`P3ATDevice` on a virtual clock and decode what it sends."""

    def __init__(self, dev: P3ATDevice) -> None:
        self.dev = dev
        self.now_s = 0.0
        self.decoder = PacketDecoder()

    def send(self, cmd: int | Command, arg: int | str | bytes | None = None) -> list[Packet]:
        return self.decoder.feed(self.dev.receive(encode_command(cmd, arg), self.now_s))

    def run(self, duration_s: float, step_s: float = 0.01) -> list[tuple[float, Packet]]:
        """Advance the clock; returns (time, packet) of everything sent meanwhile."""
        out: list[tuple[float, Packet]] = []
        end = self.now_s + duration_s
        while self.now_s < end - 1e-9:
            self.now_s = round(self.now_s + step_s, 9)
            out.extend((self.now_s, p) for p in self.decoder.feed(self.dev.advance(self.now_s)))
        return out

    def connect(self, enable: bool = True) -> None:
        for seq in (0, 1, 2):
            self.send(seq)
        self.send(Command.OPEN)
        if enable:
            self.send(Command.ENABLE, 1)


def wait_for(predicate: Callable[[], bool], timeout_s: float, step_s: float = 0.005) -> float:
    """Seconds until ``predicate()`` held (fails the test after ``timeout_s``)."""
    start = time.monotonic()
    while not predicate():
        if time.monotonic() - start > timeout_s:
            pytest.fail(f"condition not met within {timeout_s} s")
        time.sleep(step_s)
    return time.monotonic() - start


#: ``nfnav emulate ...`` is ``[*CLI, "emulate", ...]``: the CLI run by this interpreter.
CLI = [sys.executable, "-c", "from cli.main import main; raise SystemExit(main())"]


def room_args(directory: Path, start: Pose2D = START) -> list[str]:
    """``nfnav emulate p3at`` flags serving :func:`device` (the room, ``start``, the default
    :class:`EmulatorConfig`); the map is written to ``directory``."""
    path = directory / "room.json"
    path.write_text(dumps_map(room()), encoding="utf-8")
    pose = f"{start.x_m},{start.y_m},{math.degrees(start.heading_rad)}"
    return ["--map", str(path), "--start", pose]


class EmulatorProcess:
    """``nfnav emulate ARGS`` running in a child process, as a real robot runs on its own
    computer: the OS schedules it apart from the test's threads (no shared GIL).

    :attr:`urls` maps each label the child printed (``p3at``, ``hub``) to its URL: the
    constructor returns once every one of ``labels`` is served (its ready line read), or
    fails the test. :meth:`stop` ends the child (SIGTERM, then SIGKILL after a timeout);
    :attr:`exit_lines` are what it printed after its ready lines (``--report``'s JSON).
    The child's stderr goes to ``log_path`` (a pipe nobody reads could fill and block it).
    """

    def __init__(
        self,
        args: Sequence[str],
        log_path: Path,
        labels: Sequence[str] = ("p3at",),
        ready_timeout_s: float = 30.0,
    ) -> None:
        self.log_path = log_path
        self._log = log_path.open("w", encoding="utf-8")
        self.proc = subprocess.Popen(
            [*CLI, "emulate", *args],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=self._log,
            text=True,
        )
        self._lines: queue.Queue[str | None] = queue.Queue()
        assert self.proc.stdout is not None
        self._reader = threading.Thread(
            target=self._read, args=(self.proc.stdout,), name="emulator-stdout", daemon=True
        )
        self._reader.start()
        self.urls: dict[str, str] = {}
        self.exit_lines: list[str] = []
        self.returncode: int | None = None
        try:
            self._wait_ready(labels, ready_timeout_s)
        except BaseException:
            self.stop()
            raise

    def _read(self, stream: IO[str]) -> None:
        for line in stream:
            self._lines.put(line.rstrip("\n"))
        self._lines.put(None)

    def _wait_ready(self, labels: Sequence[str], timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while not set(labels) <= self.urls.keys():
            try:
                line = self._lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                pytest.fail(f"the emulator was not ready within {timeout_s} s{self._tail()}")
            if line is None:  # its stdout closed: it is exiting
                with contextlib.suppress(subprocess.TimeoutExpired):
                    self.proc.wait(timeout=5.0)
                pytest.fail(f"the emulator exited before it was ready{self._tail()}")
            label, sep, url = line.partition(": ")
            if not sep:
                pytest.fail(f"unexpected line from the emulator: {line!r}{self._tail()}")
            self.urls[label] = url

    def stop(self, timeout_s: float = 5.0) -> int:
        """End the child (idempotent): SIGTERM, SIGKILL if it is still there after
        ``timeout_s``; returns its exit status and collects what it printed."""
        if self.returncode is None:
            if self.proc.poll() is None:
                self.proc.terminate()
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            self._reader.join(timeout=timeout_s)
            assert self.proc.stdout is not None
            self.proc.stdout.close()
            self._log.close()
            while not self._lines.empty():
                line = self._lines.get_nowait()
                if line is not None:
                    self.exit_lines.append(line)
            self.returncode = self.proc.returncode
        return self.returncode

    @property
    def stderr(self) -> str:
        return self.log_path.read_text(encoding="utf-8")

    def report(self) -> dict[str, Any]:
        """The JSON object ``--report`` printed on exit (after :meth:`stop`)."""
        assert self.returncode is not None, "stop() the emulator first"
        objects = [line for line in self.exit_lines if line.startswith("{")]
        if self.returncode != 0 or len(objects) != 1:
            pytest.fail(
                f"no report from the emulator (exit {self.returncode}, printed "
                f"{self.exit_lines!r}){self._tail()}"
            )
        report: dict[str, Any] = json.loads(objects[0])
        return report

    def _tail(self) -> str:
        text = self.log_path.read_text(encoding="utf-8")[-2000:]
        status = self.proc.poll()
        return f" (exit {status}); its stderr:\n{text}" if text or status else ""


@contextmanager
def emulator_process(
    args: Sequence[str], log_path: Path, labels: Sequence[str] = ("p3at",)
) -> Iterator[EmulatorProcess]:
    """An :class:`EmulatorProcess`, stopped on the way out whatever happened (its pty or
    port goes with it)."""
    child = EmulatorProcess(args, log_path, labels)
    try:
        yield child
    finally:
        child.stop()
