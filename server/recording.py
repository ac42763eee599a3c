"""The console's recordings: the session's frames and events to an MCAP file and to Foxglove.

:class:`RecordHub` sits between the control loop and the two consumers of its frames: the
file being recorded (a :class:`core.record.Recorder`, at most one at a time) and the live
Foxglove server (:class:`server.foxglove_live.LiveFoxglove`, with ``--foxglove-port``).

Threads. The control thread builds each cycle's :class:`~core.record.RecordFrame` (under
the session's lock: ``explain()`` reads the navigator as the cycle left it) and hands it
over with :meth:`RecordHub.put_frame`, which never blocks: the frames wait in a bounded
queue (``Settings.record_queue_frames``) for the hub's writer thread, which encodes them,
writes the file and feeds Foxglove. A full queue drops the newest frame, counts it
(``dropped_frames`` in the state) and says so in a WARNING line at most every
:data:`_DROP_WARNING_PERIOD_S`; the loop never waits for the disk. Events (operator actions
and the loop's own) go through the same queue, in order with the frames, and are never
dropped. The certainty grid is the navigator's live array: the control thread copies it
only when a grid key frame is due (at most once per ``EncodeParams.grid_period_s`` of
log time), so the writer never reads an array the loop is changing.

Failures. Whatever goes wrong with the file (an exception of the recorder, the file or its
folder removed, a file that stops growing while messages are written to it: a full disk
or a failed write, which foxglove-sdk's writer reports only in its log) ends the recording
with one WARNING line, and the state's ``record.error`` says why; the loop goes on. The
Foxglove side logs its failures and keeps going.

Log time. Each consumer keeps its own clock continuous: when the simulator's time goes
back (a reset, another map) the consumer's offset grows by the jump, so a file that spans
two runs has increasing log times (the second run follows the first) and Foxglove's live
plots never run backwards. A recording that starts at a fresh run starts at its time 0.

Demonstrations. :meth:`RecordHub.mark_demo` marks, in the file being written, that from
now on an operator demonstrates one of the behaviours (a ``demo`` event, as
``nfnav run --demo-for`` writes: :meth:`core.record.Recorder.mark_demo`), until the next
mark; ``end`` ends the stretch, and so does the end of the recording. ``nfnav train``
learns from the marked stretches' cycles in which the navigator was overridden (teleop).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import re
import statistics
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

from core.nav.registry import BEHAVIOUR_NETWORKS
from core.record import DEMO_END, DEMO_EVENT, Recorder, RecordFrame, RecordingError, RecordParams
from core.record.encode import EncodeParams
from core.record.frame import GridView
from server.errors import InvalidInputError, NotAllowedError

if TYPE_CHECKING:
    from core.maps.model import Map
    from core.robots import RobotSpec
    from server.foxglove_live import LiveFoxglove

__all__ = [
    "DEMO_BEHAVIOURS",
    "RECORDING_NAME_MAX_CHARS",
    "RECORDING_NAME_PATTERN",
    "RecordHub",
    "auto_file_name",
    "file_name_for",
    "recording_name_problem",
]

_log = logging.getLogger(__name__)

RECORDING_NAME_MAX_CHARS = 100
#: A recording's name (the file's stem) or file name: letters, digits, '.', '_', '-', not
#: starting with '.' (no hidden files, no '..'), no folder separators.
RECORDING_NAME_PATTERN = r"^[A-Za-z0-9_-][A-Za-z0-9._-]*$"
_NAME_RE = re.compile(RECORDING_NAME_PATTERN)
#: What a demonstration can be marked for (:meth:`RecordHub.mark_demo`): BBFH's behaviour
#: networks, the ones ``nfnav train --behaviour`` fits.
DEMO_BEHAVIOURS: tuple[str, ...] = BEHAVIOUR_NETWORKS
_UNSAFE_RUN = re.compile(r"[^A-Za-z0-9._-]+")
_SUFFIX = ".mcap"
_DROP_WARNING_PERIOD_S = 10.0
_COSTS_KEPT = 4096  # per-cycle costs kept for the medians (about 7 minutes at 10 Hz)
# The writer takes the queued frames this often (a batch: waking it for every frame costs
# the control thread a thread switch each cycle), sooner when the queue is half full.
_BATCH_WAIT_S = 0.05


def recording_name_problem(name: str) -> str | None:
    """What makes ``name`` unusable as a recording's name, in words; None when it is fine."""
    if not name:
        return "is empty: give a name such as wall-demo"
    if len(name) > RECORDING_NAME_MAX_CHARS:
        return f"is longer than {RECORDING_NAME_MAX_CHARS} characters: shorten it"
    if ".." in name or not _NAME_RE.fullmatch(name):
        return (
            "may hold only letters, digits, '.', '_' and '-', must not start with '.' and must "
            "not contain '..' (no folders): e.g. wall-demo"
        )
    return None


def file_name_for(name: str) -> str:
    """The file name of a recording called ``name`` (``.mcap`` added unless given)."""
    return name if name.endswith(_SUFFIX) else name + _SUFFIX


def _safe_part(text: str) -> str:
    return _UNSAFE_RUN.sub("-", text).strip("-.") or "x"


def auto_file_name(map_name: str, controller: str, when: datetime | None = None) -> str:
    """``2026-12-18T04-05-00_cluttered_bbfh.mcap``: the UTC date and time, map, controller."""
    at = (when or datetime.now(UTC)).strftime("%Y-%m-%dT%H-%M-%S")
    return f"{at}_{_safe_part(map_name)}_{_safe_part(controller)}{_SUFFIX}"


class _McapErrors(logging.Filter):
    """foxglove-sdk's MCAP writer reports a failed write only in its log, then one more line
    for every message after it. This keeps the first line (its text becomes part of the
    recording's error) and drops the repeats."""

    def __init__(self) -> None:
        super().__init__()
        self.last: tuple[float, str] | None = None

    def filter(self, record: logging.LogRecord) -> bool:
        text = record.getMessage()
        if "McapError" not in text:
            return True
        if "AttemptedWriteAfterFailure" in text:
            return False
        self.last = (time.monotonic(), text)
        return True


_MCAP_ERRORS = _McapErrors()
logging.getLogger("foxglove.log_sink_set").addFilter(_MCAP_ERRORS)


def _mcap_error_since(since_monotonic: float) -> str:
    last = _MCAP_ERRORS.last
    if last is None or last[0] < since_monotonic:
        return ""
    return f" (foxglove-sdk: {last[1]})"


class _Clock:
    """Log times that never go back: after a jump back of the input (a reset, a new
    simulator) the log goes on one step after the last time, the step being the last
    forward one seen, so the first frame of the new run never shares the last one's time."""

    def __init__(self) -> None:
        self.offset_s = 0.0
        self._last_s: float | None = None
        self._step_s = 0.0

    def at(self, time_s: float) -> float:
        last = self._last_s
        if last is not None:
            if time_s < last - 1e-9:
                self.offset_s += last - time_s + self._step_s
            elif time_s > last + 1e-9:
                self._step_s = time_s - last
        self._last_s = time_s
        return time_s + self.offset_s

    def frame(self, f: RecordFrame) -> RecordFrame:
        t = self.at(f.time_s)
        off = self.offset_s
        if off == 0.0:
            return f
        return replace(
            f,
            time_s=t,
            imu=tuple(replace(s, time_s=s.time_s + off) for s in f.imu),
            rssi=tuple(replace(r, time_s=r.time_s + off) for r in f.rssi),
        )


class _FileSink:
    """One recording being written (the writer thread's; built by whoever starts it)."""

    def __init__(
        self, recorder: Recorder, *, generation: int, auto: bool, started_by: str | None
    ) -> None:
        self.recorder = recorder
        self.generation = generation
        self.auto = auto
        self.started_by = started_by
        self.clock = _Clock()
        self.started_monotonic = time.monotonic()
        self.frames = 0
        self.messages = 0
        self.bytes = 0
        self._inode = os.stat(recorder.path).st_ino
        self._json_at_growth = 0
        self._size_at_growth = -1
        self._stall_json_bytes = 3 * recorder.params.chunk_size_bytes + 65536

    @property
    def path(self) -> Path:
        return self.recorder.path

    def frame(self, frame: RecordFrame) -> None:
        self.recorder.write_cycle(self.clock.frame(frame))
        self.frames += 1

    def event(
        self, kind: str, detail: str, who: str | None, time_s: float, *, warning: bool
    ) -> None:
        self.recorder.event(kind, detail, who, self.clock.at(time_s), warning=warning)

    def map(self, world_map: Map) -> None:
        self.recorder.write_map(world_map)

    def check(self) -> str | None:
        """Why the file can no longer be written (None while it can): it is gone, or it
        stopped growing although more than three chunks of messages were written to it."""
        path = self.recorder.path
        try:
            st = os.stat(path)
        except FileNotFoundError:
            return f"the file was removed (or its folder {path.parent}); what followed is lost"
        except OSError as exc:
            return f"the file cannot be looked at ({exc.strerror or exc})"
        if st.st_ino != self._inode:
            return "the file was replaced by another one"
        stats = self.recorder.stats()
        self.messages = stats.messages
        self.bytes = st.st_size
        if st.st_size != self._size_at_growth:
            self._size_at_growth = st.st_size
            self._json_at_growth = stats.json_bytes
        elif stats.json_bytes - self._json_at_growth > self._stall_json_bytes:
            return (
                f"the file stopped growing while {stats.json_bytes - self._json_at_growth} "
                "bytes of messages were written to it: the disk is full or the writes fail"
                + _mcap_error_since(self.started_monotonic)
                + " (free some space or choose another folder)"
            )
        return None

    def close(self, end: Mapping[str, object]) -> None:
        try:
            self.recorder.write_metadata("nfnav.end", end)
        finally:
            self.recorder.close()
        with contextlib.suppress(OSError):
            self.bytes = os.stat(self.recorder.path).st_size
        self.messages = self.recorder.stats().messages


@dataclass(frozen=True, slots=True)
class _Frame:
    frame: RecordFrame


@dataclass(frozen=True, slots=True)
class _Event:
    kind: str
    detail: str
    who: str | None
    time_s: float
    warning: bool


@dataclass(frozen=True, slots=True)
class _MapChanged:
    world_map: Map
    time_s: float


@dataclass(frozen=True, slots=True)
class _Open:
    sink: _FileSink


@dataclass(frozen=True, slots=True)
class _Close:
    generation: int
    reason: str
    who: str | None
    done: threading.Event


@dataclass(frozen=True, slots=True)
class _Quit:
    pass


_Item = _Frame | _Event | _MapChanged | _Open | _Close | _Quit


def _percentile(values: list[float], q: float) -> float | None:
    if not values:
        return None
    ordered = sorted(values)
    k = min(len(ordered) - 1, max(0, math.ceil(q / 100.0 * len(ordered)) - 1))
    return round(ordered[k], 1)


class RecordHub:
    """See the module docstring. The session calls everything but the writer's own
    methods under its lock; :meth:`status` may be called from any thread.

    ``queue_frames``: the most frames waiting for the writer (more are dropped);
    ``health_period_s``: how often the file's health is checked; ``on_change``: called
    (from the writer thread) when the state changed on its own (a recording failed), must
    not block.
    """

    def __init__(
        self,
        *,
        queue_frames: int = 100,
        health_period_s: float = 1.0,
        record_params: RecordParams | None = None,
        on_change: Callable[[], None] = lambda: None,
    ) -> None:
        if queue_frames < 1:
            raise ValueError(f"queue_frames must be >= 1, got {queue_frames}")
        self.queue_frames = queue_frames
        self.health_period_s = health_period_s
        self.record_params = record_params or RecordParams()
        self.on_change = on_change
        self._cv = threading.Condition()
        self._queue: deque[_Item] = deque()
        self._frames_queued = 0
        self._wake_now = False  # under self._cv: the writer should not wait for the batch
        self._thread: threading.Thread | None = None
        self._live: LiveFoxglove | None = None
        # Under self._cv: what the session and the state read.
        self._generation = 0
        self._active: _FileSink | None = None  # the recording being written (for status)
        self._since_unix_s: float | None = None
        self._last_file: str | None = None
        self._error = ""
        self._demo: tuple[str, str | None] | None = None  # (behaviour, who) demonstrated now
        self._dropped = 0  # frames of the current recording the writer never got
        self._dropped_live = 0
        self._last_drop_warning = -math.inf
        self._cycle_us: deque[float] = deque(maxlen=_COSTS_KEPT)
        self._write_us: deque[float] = deque(maxlen=_COSTS_KEPT)
        # The control thread's: when the next grid key frame is due.
        self._grid_period_s = EncodeParams().grid_period_s
        self._grid_copied_s: float | None = None
        # The writer thread's.
        self._file: _FileSink | None = None
        self._live_clock = _Clock()
        self._live_failed = False

    # -- lifetime ---------------------------------------------------------------------------
    def start(self) -> None:
        if self._thread is not None and self._thread.is_alive():
            return
        self._thread = threading.Thread(target=self._work, name="record-writer", daemon=True)
        self._thread.start()

    def attach_live(self, live: LiveFoxglove, world_map: Map, time_s: float) -> None:
        """Feed ``live`` from now on (its map first)."""
        with self._cv:
            self._live = live
            self._queue.append(_MapChanged(world_map, time_s))
            self._wake()

    @property
    def live(self) -> LiveFoxglove | None:
        return self._live

    def close(self, timeout_s: float = 10.0) -> None:
        """Finish the file being written (if any), stop the live server and the thread."""
        with self._cv:
            if self._active is not None:
                self._queue.append(
                    _Close(self._generation, "the console shut down", None, threading.Event())
                )
                self._active = None
            self._queue.append(_Quit())
            self._wake()
        thread = self._thread
        if thread is not None:
            thread.join(timeout_s)
            if thread.is_alive():
                _log.warning("the record writer did not finish within %.0f s", timeout_s)
        self._thread = None
        if self._file is not None:  # no thread ran (never started), or it hung
            with contextlib.suppress(Exception):
                self._file.close({"reason": "the console shut down"})
            self._file = None
        live, self._live = self._live, None
        if live is not None:
            with contextlib.suppress(Exception):
                live.close()

    def _wake(self) -> None:
        """Under ``self._cv``: the writer takes the queue now (a stop, the shutdown ...)."""
        self._wake_now = True
        self._cv.notify()

    # -- what the session calls (under its lock) ---------------------------------------------
    @property
    def wants_frames(self) -> bool:
        """True while anything consumes frames: a file, or a client of the live server."""
        if self._active is not None:
            return True
        live = self._live
        return live is not None and live.watched

    @property
    def recording(self) -> bool:
        return self._active is not None

    @property
    def recording_auto(self) -> bool:
        active = self._active
        return active is not None and active.auto

    @property
    def current_file(self) -> str | None:
        active = self._active
        return None if active is None else active.path.name

    def start_file(
        self,
        path: Path,
        *,
        robot: RobotSpec,
        meta: Mapping[str, object],
        world_map: Map,
        auto: bool,
        who: str | None,
    ) -> None:
        """Open a recording at ``path`` (raises :class:`RecordingError` saying why not)."""
        if self._active is not None:
            raise RecordingError(f"already recording to {self._active.path.name}")
        recorder = Recorder(path, robot=robot, meta=meta, params=self.record_params)
        try:
            recorder.write_map(world_map)
            with self._cv:
                self._generation += 1
                sink = _FileSink(recorder, generation=self._generation, auto=auto, started_by=who)
        except BaseException:
            with contextlib.suppress(Exception):
                recorder.close()
            raise
        with self._cv:
            self._active = sink
            self._since_unix_s = time.time()
            self._error = ""
            self._demo = None
            self._dropped = 0
            self._grid_copied_s = None  # the new file's first frame carries the grid
            self._queue.append(_Open(sink))
            self._wake()
        _log.info("recording to %s", path)

    def stop_file(self, reason: str, who: str | None) -> threading.Event:
        """End the recording (the writer closes the file); the event is set once it is
        closed. Without a recording the event is already set."""
        done = threading.Event()
        with self._cv:
            if self._active is None:
                done.set()
                return done
            self._queue.append(_Close(self._generation, reason, who, done))
            self._active = None
            self._demo = None
            self._wake()
        return done

    def abort_file(self, reason: str) -> None:
        """End the recording after a failure on the session's side (WARNING, the reason in
        the state); the writer closes what it has."""
        with self._cv:
            active = self._active
            if active is None:
                return
            self._error = f"the recording {active.path.name} stopped: {reason}"
            self._queue.append(
                _Close(self._generation, f"failed: {reason}", None, threading.Event())
            )
            self._active = None
            self._demo = None
            self._wake()
        _log.warning("recording %s stopped: %s; the robot goes on without it", active.path, reason)

    def note_error(self, text: str) -> None:
        """Say in the state why nothing is recorded (a recording that could not start)."""
        with self._cv:
            self._error = text

    def put_frame(self, frame: RecordFrame, cost_us: float | None = None) -> None:
        """Queue one cycle's frame for the writer; never blocks (see the module docstring)."""
        with self._cv:
            if cost_us is not None:
                self._cycle_us.append(cost_us)
            if self._frames_queued >= self.queue_frames:
                if self._active is not None:
                    self._dropped += 1
                self._dropped_live += 1
                now = time.monotonic()
                warn = now - self._last_drop_warning >= _DROP_WARNING_PERIOD_S
                if warn:
                    self._last_drop_warning = now
                dropped = self._dropped if self._active is not None else self._dropped_live
            else:
                self._queue.append(_Frame(frame))
                self._frames_queued += 1
                if self._frames_queued * 2 >= self.queue_frames:
                    self._wake()
                return
        if warn:
            _log.warning(
                "recording: the writer fell %d frames behind; %d frame(s) dropped so far (the "
                "control loop does not wait for it)",
                self.queue_frames,
                dropped,
            )

    def grid_due(self, time_s: float) -> bool:
        """Whether this cycle's frame should carry a copy of the grid (a key frame may be
        written): the first frame, after ``grid_period_s`` of log time, or after a jump
        back in time."""
        last = self._grid_copied_s
        if last is None or time_s < last or time_s - last >= self._grid_period_s:
            self._grid_copied_s = time_s
            return True
        return False

    @staticmethod
    def copy_grid(view: GridView | None) -> GridView | None:
        if view is None:
            return None
        return GridView(view.cells.copy(), view.origin_xy_m, view.cell_m, view.limit)

    def event(
        self,
        kind: str,
        detail: str,
        who: str | None,
        time_s: float,
        *,
        warning: bool = False,
    ) -> None:
        """Mark an event in the file being written and on the live server (none: nothing)."""
        if not self.wants_frames:
            return
        with self._cv:
            self._queue.append(_Event(kind, detail, who, time_s, warning))  # in the next batch

    @property
    def demo_for(self) -> str | None:
        """The behaviour being demonstrated in the recording (None: no demonstration)."""
        demo = self._demo
        return None if demo is None else demo[0]

    def mark_demo(self, behaviour: str, who: str | None, time_s: float) -> None:
        """Mark in the file being written that from ``time_s`` on ``who`` demonstrates
        ``behaviour`` (one of :data:`DEMO_BEHAVIOURS`), until the next mark; ``end`` ends
        the stretch. :class:`InvalidInputError` for another name, :class:`NotAllowedError`
        when nothing is recorded or ``end`` comes without a demonstration."""
        if behaviour != DEMO_END and behaviour not in DEMO_BEHAVIOURS:
            raise InvalidInputError(
                f"behaviour {behaviour!r}: choose one of {', '.join(DEMO_BEHAVIOURS)}, or "
                f"{DEMO_END!r} to end the demonstration"
            )
        with self._cv:
            if self._active is None:
                raise NotAllowedError(
                    "nothing is being recorded: a demonstration is marked in a recording; start "
                    "one (POST /api/record/start), then mark the demonstration"
                )
            if behaviour == DEMO_END and self._demo is None:
                raise NotAllowedError(
                    "no demonstration is being marked: there is nothing to end (choose a "
                    "behaviour to start one)"
                )
            self._demo = None if behaviour == DEMO_END else (behaviour, who)
            self._queue.append(_Event(DEMO_EVENT, behaviour, who, time_s, False))

    def map_changed(self, world_map: Map, time_s: float) -> None:
        if self._active is None and self._live is None:
            return  # (the live server keeps the map for clients to come)
        with self._cv:
            self._queue.append(_MapChanged(world_map, time_s))

    # -- what everyone may read ---------------------------------------------------------------
    def status(self) -> dict[str, object]:
        """The ``record`` key of the published state (layout in :mod:`server.telemetry`)."""
        with self._cv:
            active = self._active
            since = self._since_unix_s if active is not None else None
            return {
                "recording": active is not None,
                "file": None if active is None else active.path.name,
                "auto": active is not None and active.auto,
                "bytes": 0 if active is None else active.bytes,
                "messages": 0 if active is None else active.messages,
                "dropped_frames": self._dropped,
                "since_unix_s": since,
                "elapsed_s": None if since is None else max(0.0, time.time() - since),
                "error": self._error,
                "last_file": self._last_file,
                "demo_for": None if self._demo is None else self._demo[0],
                "demo_by": None if self._demo is None else self._demo[1],
            }

    def costs(self) -> dict[str, float | None]:
        """Per-cycle costs in µs: the control thread's part (building and queueing the
        frame) and the writer's (encoding, the file, Foxglove), median and p99."""
        with self._cv:
            cycle, write = list(self._cycle_us), list(self._write_us)
        return {
            "control_thread_us_median": round(statistics.median(cycle), 1) if cycle else None,
            "control_thread_us_p99": _percentile(cycle, 99),
            "writer_us_median": round(statistics.median(write), 1) if write else None,
            "writer_us_p99": _percentile(write, 99),
        }

    # -- the writer thread ----------------------------------------------------------------------
    def _work(self) -> None:
        next_check = time.monotonic() + self.health_period_s
        while True:
            with self._cv:
                if not self._wake_now:
                    self._cv.wait(_BATCH_WAIT_S)
                self._wake_now = False
                items = list(self._queue)
                self._queue.clear()
                self._frames_queued = 0
            for item in items:
                if isinstance(item, _Quit):
                    self._finish_file("the console shut down", None)
                    return
                try:
                    self._handle(item)
                except Exception:  # never let the writer die: the next item may be fine
                    _log.debug("record writer: unexpected failure", exc_info=True)
            self._poll_live()
            now = time.monotonic()
            if now >= next_check:
                next_check = now + self.health_period_s
                self._check_file()

    def _handle(self, item: _Item) -> None:
        live = self._live
        if isinstance(item, _Frame):
            t0 = time.perf_counter_ns()
            frame = item.frame
            self._to_file(lambda f: f.frame(frame))
            if live is not None:
                self._to_live(live.frame, self._live_clock.frame(frame))
            with self._cv:
                self._write_us.append((time.perf_counter_ns() - t0) / 1000.0)
        elif isinstance(item, _Event):
            e = item
            self._to_file(lambda f: f.event(e.kind, e.detail, e.who, e.time_s, warning=e.warning))
            if live is not None:
                at = self._live_clock.at(e.time_s)
                self._to_live(live.event, e.kind, e.detail, e.who, at, e.warning)
        elif isinstance(item, _MapChanged):
            world_map = item.world_map
            self._to_file(lambda f: f.map(world_map))
            if live is not None:
                self._to_live(live.map, world_map, self._live_clock.at(item.time_s))
        elif isinstance(item, _Open):
            if self._file is not None:  # cannot happen: a close always comes first
                self._finish_file("another recording started", None)
            self._file = item.sink
        elif isinstance(item, _Close):
            file = self._file
            if file is not None and file.generation == item.generation:
                self._finish_file(item.reason, item.who)
            item.done.set()

    def _to_file(self, write: Callable[[_FileSink], None]) -> None:
        file = self._file
        if file is None:
            return
        try:
            write(file)
        except Exception as exc:
            self._fail(f"{type(exc).__name__}: {exc}")

    def _to_live(self, publish: Callable[..., None], *args: object) -> None:
        try:
            publish(*args)
        except Exception as exc:
            if not self._live_failed:
                self._live_failed = True
                _log.warning("Foxglove live server: %s: %s (it goes on)", type(exc).__name__, exc)
            else:
                _log.debug("Foxglove live server failure", exc_info=True)

    def _poll_live(self) -> None:
        live = self._live
        if live is not None:
            self._to_live(live.poll)

    def _check_file(self) -> None:
        file = self._file
        if file is None:
            return
        problem = file.check()
        if problem is not None:
            self._fail(problem)

    def _finish_file(self, reason: str, who: str | None) -> None:
        """Close the file normally (the writer's side of a stop)."""
        file, self._file = self._file, None
        if file is None:
            return
        end: dict[str, object] = {"reason": reason, "stopped_by": who, "frames": file.frames}
        error = ""
        try:
            file.close(end)
        except Exception as exc:
            error = f"closing {file.path.name} failed: {type(exc).__name__}: {exc}"
            _log.warning("recording %s: %s", file.path, error)
        with self._cv:
            self._last_file = file.path.name
            if error:
                self._error = error
        _log.info(
            "recording %s ended (%s): %d bytes, %d messages",
            file.path,
            reason,
            file.bytes,
            file.messages,
        )
        self.on_change()

    def _fail(self, reason: str) -> None:
        """End the file being written after a failure: WARNING, the reason in the state."""
        file, self._file = self._file, None
        if file is None:
            return
        _log.warning("recording %s stopped: %s; the robot goes on without it", file.path, reason)
        with contextlib.suppress(Exception):
            file.close({"reason": f"failed: {reason}"})
        with self._cv:
            if self._active is file:
                self._active = None
                self._demo = None
            self._error = f"the recording {file.path.name} stopped: {reason}"
            if file.path.exists():
                self._last_file = file.path.name
        self.on_change()
