"""A recording played back to the console's viewers (``nfnav replay FILE.mcap [FILE2]``).

:class:`ReplaySource` is a :class:`server.stream.StreamSource`, like the robot session: the
websocket sends its states and grid frames exactly as it sends a live session's (snapshot,
deltas, world, binary grid frames), so the browser console shows a recording with the
panels it shows a robot with. The states are :class:`core.record.replay.Timeline`'s, with
what a player knows added: ``seq`` (one more per state published, whichever way the
playback moved, so viewers always see a newer state), ``stamp_unix_s`` (when it was
published), ``run_state`` (``running`` while playing, ``finished`` at the last cycle,
``paused`` otherwise), ``speed`` (the playback's factor) and ``replay`` (the layout of
:class:`server.wire.ReplayState`).

Playback: :meth:`play`, :meth:`pause`, :meth:`set_speed` (0.1x to 20x real time),
:meth:`seek` (to a time of the recording's clock, clamped to its span; the cycle at or
before it) and :meth:`step` (cycles forward or back; it pauses, as a frame step does). A
clock task on the event loop (:meth:`start`) advances the shown cycle in real time times
the speed: it sleeps until the next cycle is due and wakes at once when a control changes
the playback; past the last cycle it stops. Play at the end starts again from the start.

A second recording plays beside the first at the same time since its start: its true pose,
its trajectory so far (thinned to points :data:`OTHER_TRAJECTORY_STEP_M` apart), its speed
and command are in ``replay.others``; it is drawn on the first recording's map.

Threads: controls come from the REST handlers and the clock runs on the event loop, one at
a time; :attr:`lock` is there for the websocket, which reads a state and its grid under it.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import threading
import time
from collections.abc import Sequence

from core.maps.model import Map
from core.record.replay import Timeline
from core.robots import RobotSpec
from server.grid_codec import GridFrame
from server.schemas import REPLAY_MAX_SPEED, REPLAY_MIN_SPEED
from server.session import with_obstacle_ids
from server.telemetry import finite_json

__all__ = ["OTHER_TRAJECTORY_STEP_M", "ReplaySource", "speed_problem"]

#: A second recording's trajectory keeps points at least this far apart (it travels in
#: every state: a 10-minute run is some hundreds of points, not six thousand).
OTHER_TRAJECTORY_STEP_M = 0.05
_LONGEST_SLEEP_S = 0.5  # the clock re-reads the time at least this often while playing


def speed_problem(speed: float) -> str | None:
    """Why ``speed`` is not a playback speed, in words; None when it is one."""
    if not (math.isfinite(speed) and REPLAY_MIN_SPEED <= speed <= REPLAY_MAX_SPEED):
        return (
            f"speed {speed:g}: give a factor of real time from {REPLAY_MIN_SPEED:g} to "
            f"{REPLAY_MAX_SPEED:g} (1 plays as recorded)"
        )
    return None


class _Other:
    """A second recording: its timeline and its thinned trajectory (cycle index, x, y)."""

    def __init__(self, timeline: Timeline) -> None:
        self.timeline = timeline
        self.indices: list[int] = []
        self.points: list[list[float]] = []
        for i in range(timeline.cycles):
            p = timeline.pose_true(i)
            if p is None:
                continue
            if self.points:
                last = self.points[-1]
                if math.hypot(p[0] - last[0], p[1] - last[1]) < OTHER_TRAJECTORY_STEP_M:
                    continue
            self.indices.append(i)
            self.points.append([p[0], p[1]])

    def at(self, since_start_s: float) -> dict[str, object]:
        tl = self.timeline
        j = tl.index_at(tl.start_s + since_start_s)
        pose = tl.pose_true(j)
        speed, _turn = tl.speed_estimate(j)
        return {
            "file": tl.name,
            "controller": tl.controller,
            "time_s": tl.times_s[j],
            "pose": None
            if pose is None
            else {"x_m": pose[0], "y_m": pose[1], "heading_rad": pose[2]},
            "speed_mps": speed,
            "command": tl.command(j),
        }

    def path(self) -> dict[str, object]:
        """The whole thinned path (:class:`server.wire.ReplayPathOut`)."""
        tl = self.timeline
        return {
            "file": tl.name,
            "controller": tl.controller,
            "time_s": [tl.times_s[i] for i in self.indices],
            "xy_m": self.points,
        }


class ReplaySource:
    """See the module docstring. ``timelines[0]`` is shown; a second one plays beside it."""

    def __init__(
        self, timelines: Sequence[Timeline], *, speed: float = 1.0, playing: bool = False
    ) -> None:
        if not timelines:
            raise ValueError("a replay needs at least one recording")
        problem = speed_problem(speed)
        if problem is not None:
            raise ValueError(problem)
        self.primary = timelines[0]
        self._others = [_Other(t) for t in timelines[1:]]
        self.files = [t.name for t in timelines]
        self.map: Map = with_obstacle_ids(self.primary.map)
        self.map_version = 1
        self.robot: RobotSpec = self.primary.robot
        self.lock = threading.RLock()
        self.seq = 0
        self.index = 0
        self.playing = False
        self.speed = speed
        self.stamp_unix_s = time.time()
        self._events = [m.as_json() for m in self.primary.markers()]
        self._anchor = (time.monotonic(), self.primary.start_s)  # (wall, recording) time
        self._state_cache: tuple[int, dict[str, object]] | None = None
        self._grid_cache: tuple[int, GridFrame] | None = None
        self._trajectory: list[tuple[float, float, float, float]] | None = None
        self._published = asyncio.Event()
        self._changed = asyncio.Event()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._loop_thread: int | None = None
        self._task: asyncio.Task[None] | None = None
        if playing:
            self.play()

    # -- the clock ------------------------------------------------------------------------
    def start(self) -> None:
        """Start the clock task; call from the event loop that serves the viewers."""
        if self._task is not None and not self._task.done():
            return
        self._loop = asyncio.get_running_loop()
        self._loop_thread = threading.get_ident()
        self._task = self._loop.create_task(self._clock(), name="replay-clock")

    async def close(self) -> None:
        task, self._task = self._task, None
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task

    async def _clock(self) -> None:
        tl = self.primary
        while True:
            if not self.playing:
                self._changed.clear()
                await self._changed.wait()
                continue
            wall0, t0 = self._anchor
            target_s = t0 + (time.monotonic() - wall0) * self.speed
            with self.lock:
                i = max(self.index, tl.index_at(target_s))
                if i != self.index:
                    self.index = i
                    self._publish()
                if i >= tl.cycles - 1:
                    self.playing = False
                    self._publish()
                    continue
            due_s = wall0 + (tl.times_s[i + 1] - t0) / self.speed - time.monotonic()
            self._changed.clear()  # (set by the publish above, too)
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(
                    self._changed.wait(), timeout=min(max(due_s, 0.0), _LONGEST_SLEEP_S)
                )

    # -- playback controls ----------------------------------------------------------------
    def play(self) -> None:
        """Play from the cycle shown (from the start when it is the last)."""
        with self.lock:
            if self.index >= self.primary.cycles - 1:
                self.index = 0
            self.playing = True
            self._reanchor()
            self._publish()

    def pause(self) -> None:
        with self.lock:
            self.playing = False
            self._publish()

    def set_speed(self, speed: float) -> None:
        problem = speed_problem(speed)
        if problem is not None:
            raise ValueError(problem)
        with self.lock:
            self.speed = speed
            self._reanchor()
            self._publish()

    def seek(self, time_s: float) -> None:
        """Show the cycle at or before ``time_s`` (clamped to the recording's span)."""
        tl = self.primary
        if not math.isfinite(time_s):
            raise ValueError(f"time_s {time_s}: give a time in seconds")
        with self.lock:
            self.index = tl.index_at(min(max(time_s, tl.start_s), tl.end_s))
            self._reanchor()
            self._publish()

    def step(self, cycles: int) -> None:
        """Move ``cycles`` cycles (negative: back), stopping at either end; pauses."""
        with self.lock:
            self.playing = False
            self.index = min(max(self.index + cycles, 0), self.primary.cycles - 1)
            self._publish()

    def _reanchor(self) -> None:
        self._anchor = (time.monotonic(), self.primary.times_s[self.index])

    def _publish(self) -> None:
        """A newer state: wake the websocket senders and the clock (from any thread)."""
        self.seq += 1
        self.stamp_unix_s = time.time()
        loop = self._loop
        if loop is None or threading.get_ident() == self._loop_thread:
            self._wake()
        else:
            with contextlib.suppress(RuntimeError):  # the event loop has closed
                loop.call_soon_threadsafe(self._wake)

    def _wake(self) -> None:
        self._published.set()
        self._published = asyncio.Event()
        self._changed.set()

    async def wait_newer(self, seq: int, timeout_s: float) -> None:
        """Return when the published state is newer than ``seq`` (or after the timeout)."""
        if self.seq != seq:
            return
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(self._published.wait(), timeout=timeout_s)

    # -- what viewers see -----------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return self.primary.times_s[self.index]

    @property
    def run_state(self) -> str:
        if self.playing:
            return "running"
        return "finished" if self.index >= self.primary.cycles - 1 else "paused"

    def status(self, *, full: bool = False) -> dict[str, object]:
        """The state's ``replay`` key (:class:`server.wire.ReplayState`), its numbers rounded
        as the state's are (:func:`server.telemetry.finite_json`); ``full`` adds what does
        not change while it plays, for ``GET /api/replay`` (:class:`server.schemas.ReplayOut`):
        the events and the other recordings' paths."""
        with self.lock:
            tl = self.primary
            since_start_s = self.time_s - tl.start_s
            status = {
                "files": list(self.files),
                "time_s": self.time_s,
                "start_s": tl.start_s,
                "end_s": tl.end_s,
                "cycle": self.index,
                "cycles": tl.cycles,
                "period_s": tl.period_s,
                "playing": self.playing,
                "speed": self.speed,
                "map_from": tl.map_from,
                "others": [o.at(since_start_s) for o in self._others],
            }
            if full:
                status["events"] = self._events
                status["paths"] = [o.path() for o in self._others]
        clean = finite_json(status)
        assert isinstance(clean, dict)
        return clean

    def state(self) -> dict[str, object]:
        """The state of the cycle shown (layout in the module docstring), cached per seq."""
        with self.lock:
            cached = self._state_cache
            if cached is not None and cached[0] == self.seq:
                return cached[1]
            state = self.primary.state(self.index)
            state.update(
                seq=self.seq,
                run_state=self.run_state,
                speed=self.speed,
                replay=self.status(),
            )
            clean = finite_json(state)
            assert isinstance(clean, dict)
            clean["stamp_unix_s"] = self.stamp_unix_s
            self._state_cache = (self.seq, clean)
            return clean

    def ready_snapshot(self) -> tuple[dict[str, object], GridFrame | None]:
        """The shown state and grid: the clock and the controls run on the event loop, so
        the lock is never held by another thread for long."""
        with self.lock:
            return self.state(), self.grid_frame()

    def grid_frame(self) -> GridFrame | None:
        """The recorded certainty grid at the cycle shown (None: the recording has none)."""
        with self.lock:
            grid = self.primary.grid(self.index)
            if grid is None:
                return None
            cached = self._grid_cache
            if cached is not None and cached[0] == grid.index:
                return cached[1]
            frame = GridFrame(grid.cells, grid.origin_xy_m, grid.cell_m, grid.limit)
            self._grid_cache = (grid.index, frame)
            return frame

    def trajectory(self) -> list[tuple[float, float, float, float]]:
        """The shown recording's whole true trajectory: (time_s, x_m, y_m, heading_rad)."""
        if self._trajectory is None:
            self._trajectory = self.primary.trajectory()
        return self._trajectory
