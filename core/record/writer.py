"""The recorder: frames and events into a chunked, crash-safe MCAP file.

:class:`Recorder` owns a :class:`foxglove.Context` with the channels of
:mod:`core.record.channels` and foxglove-sdk's MCAP writer as its sink. Messages are JSON
(msgspec encodes them) and go into zstd-compressed chunks of about
``RecordParams.chunk_size_bytes`` (uncompressed); the writer puts each finished chunk on
disk with its length, so after a crash (even SIGKILL) every finished chunk stays readable
and :func:`core.record.read_recording` reads up to the last one. Closing adds the summary
and index (seekable reading) and the final grid.

Another sink on :attr:`Recorder.context` (e.g. ``foxglove.start_server(context=...)``)
receives the same messages live.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Literal

import msgspec
import numpy as np

from core.record import channels as ch
from core.record.encode import (
    EncodeParams,
    FrameEncoder,
    Message,
    event_messages,
    json_enc_hook,
    map_message,
)
from core.record.errors import RecordingError
from core.record.events import EventDetector
from core.record.frame import RecordFrame

if TYPE_CHECKING:
    import foxglove

    from core.maps.model import Map
    from core.robots import RobotSpec

__all__ = ["DEMO_END", "DEMO_EVENT", "FORMAT_VERSION", "RecordParams", "Recorder", "RecorderStats"]

#: The layout of nfnav recordings (channels, schemas, metadata); bumped when it changes.
FORMAT_VERSION = 1

#: The event kind that marks a demonstration (:meth:`Recorder.mark_demo`): its detail is the
#: behaviour the demonstration is for, or :data:`DEMO_END` where it stops.
DEMO_EVENT = "demo"
DEMO_END = "end"

Compression = Literal["zstd", "lz4", "none"]


@dataclass(frozen=True, slots=True)
class RecordParams:
    """How a recording is written.

    ``chunk_size_bytes``: the uncompressed size at which a chunk is finished and put on
    disk (the most a crash can lose); ``compression`` of chunks; ``compression_threads``: 0
    compresses on the caller's thread (no extra core taken); ``encode`` the grid and plan
    rates; ``auto_events``: mark escapes, replans, collisions ... (:mod:`core.record.events`);
    ``overwrite`` an existing file instead of refusing.
    """

    chunk_size_bytes: int = 256 * 1024
    compression: Compression = "zstd"
    compression_threads: int = 0
    encode: EncodeParams = field(default_factory=EncodeParams)
    auto_events: bool = True
    overwrite: bool = False

    def __post_init__(self) -> None:
        if self.chunk_size_bytes < 1024:
            raise ValueError(f"chunk_size_bytes must be >= 1024, got {self.chunk_size_bytes}")
        if self.compression not in ("zstd", "lz4", "none"):
            raise ValueError(f"compression must be zstd, lz4 or none, got {self.compression!r}")
        if self.compression_threads < 0:
            raise ValueError(f"compression_threads must be >= 0, got {self.compression_threads}")


@dataclass(frozen=True, slots=True)
class RecorderStats:
    """What was written: cycles, messages, JSON bytes before compression, and the wall
    time of each :meth:`Recorder.write_cycle` (µs)."""

    cycles: int
    messages: int
    json_bytes: int
    write_us: tuple[float, ...]

    def write_us_percentile(self, q: float) -> float:
        return float(np.percentile(self.write_us, q)) if self.write_us else 0.0


def _json_text(value: object) -> str:
    return json.dumps(value, default=json_enc_hook, allow_nan=False)


def _safe(value: object) -> object:
    """``value`` with non-finite floats as None (JSON has no NaN)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {str(k): _safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_safe(v) for v in value]
    return value


class Recorder:
    """Write one run to ``path`` (see the module docstring).

    ``robot`` gives the sonar mounts (the /sonar points) and is attached as ``robot.json``;
    ``meta`` (JSON-able values: map, controller, seed ...) becomes the ``nfnav`` metadata
    record. Use as a context manager, or call :meth:`close`.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        robot: RobotSpec,
        meta: Mapping[str, object] | None = None,
        params: RecordParams | None = None,
    ) -> None:
        import foxglove
        from foxglove.mcap import MCAPCompression, MCAPWriteOptions

        self.params = params or RecordParams()
        self.path = Path(path)
        if self.path.is_dir():
            raise RecordingError(f"{self.path} is a folder: give a file name such as run.mcap")
        if not self.path.parent.is_dir():
            raise RecordingError(
                f"cannot create {self.path}: the folder {self.path.parent} does not exist"
            )
        compression = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4, "none": None}
        options = MCAPWriteOptions(
            compression=compression[self.params.compression],
            chunk_size=self.params.chunk_size_bytes,
            compression_threads=self.params.compression_threads,
        )
        self._context = foxglove.Context()
        try:
            self._writer = foxglove.open_mcap(
                self.path,
                allow_overwrite=self.params.overwrite,
                context=self._context,
                writer_options=options,
            )
        except FileExistsError:
            raise RecordingError(
                f"{self.path} exists: choose another file name or remove it first"
            ) from None
        except OSError as exc:
            raise RecordingError(f"cannot create {self.path}: {exc.strerror or exc}") from None
        self._channels: dict[str, foxglove.Channel] = ch.open_channels(
            self._context, metadata=ch.sensor_metadata(robot)
        )
        self._json = msgspec.json.Encoder(enc_hook=json_enc_hook)
        self._encoder = FrameEncoder(robot, self.params.encode)
        self._events = EventDetector()
        self._closed = False
        self._cycles = 0
        self._messages = 0
        self._json_bytes = 0
        self._write_us: list[float] = []
        self._last_time_s = 0.0
        header: dict[str, object] = {
            "format_version": FORMAT_VERSION,
            "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            "robot": robot.name,
        }
        self.write_metadata("nfnav", {**header, **(meta or {})})
        robot_json = _json_text(_safe(dataclasses.asdict(robot)))
        self.attach("robot.json", robot_json.encode(), "application/json")

    # -- context manager ------------------------------------------------------------------
    def __enter__(self) -> Recorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def context(self) -> foxglove.Context:
        """The foxglove context the channels live on (attach a live server here)."""
        return self._context

    @property
    def closed(self) -> bool:
        return self._closed

    # -- writing --------------------------------------------------------------------------
    def write_cycle(self, frame: RecordFrame) -> None:
        """Record one cycle (and the events it implies); log time = ``frame.time_s``."""
        t0 = time.perf_counter_ns()
        self._check_open()
        self._last_time_s = frame.time_s
        self._log(self._encoder.encode(frame))
        if self.params.auto_events:
            for e in self._events.update(frame):
                level = 3 if e.warning else 2
                self._log(event_messages(frame.time_s, e.kind, e.detail, e.who, level))
        self._cycles += 1
        self._write_us.append((time.perf_counter_ns() - t0) / 1000.0)

    def event(
        self,
        kind: str,
        detail: str = "",
        who: str | None = None,
        time_s: float | None = None,
        *,
        warning: bool = False,
    ) -> None:
        """Mark an operator action or a moment (teleop, mode, map_edit, stop ...) at
        ``time_s`` (default: the last cycle's time)."""
        self._check_open()
        if not kind:
            raise ValueError("an event needs a kind (teleop, mode, map_edit, stop, ...)")
        at = self._last_time_s if time_s is None else time_s
        self._log(event_messages(at, kind, detail, who, 3 if warning else 2))

    def mark_demo(self, behaviour: str, who: str = "operator", time_s: float | None = None) -> None:
        """Mark that from ``time_s`` on (default: the last cycle's time) ``who`` drives a
        demonstration for ``behaviour`` (``wall_following_left``, ...), until the next mark;
        ``behaviour=DEMO_END`` ends it. ``nfnav train`` takes, from each marked stretch of a
        recording, the cycles in which the navigator was overridden (``/nav/state``)."""
        if not behaviour:
            raise ValueError(f"a demo mark needs a behaviour name (or {DEMO_END!r})")
        self.event(DEMO_EVENT, behaviour, who, time_s)

    def write_map(self, world_map: Map) -> None:
        """The map as the ``map.json`` attachment (nfnav's map format) and a /map scene."""
        from core.maps.jsonfmt import dumps_map

        self._check_open()
        self.attach("map.json", dumps_map(world_map).encode(), "application/json")
        self._log([map_message(world_map, self._last_time_s, self.params.encode.map_thickness_m)])

    def write_metadata(self, name: str, values: Mapping[str, object]) -> None:
        """A metadata record; each value is stored as JSON text (MCAP metadata is strings)."""
        self._check_open()
        self._writer.write_metadata(name, {str(k): _json_text(_safe(v)) for k, v in values.items()})

    def attach(self, name: str, data: bytes, media_type: str) -> None:
        """A file stored beside the messages (the map, the robot, a parameter file)."""
        self._check_open()
        ns = max(0, round(self._last_time_s * 1e9))
        self._writer.attach(
            log_time=ns, create_time=time.time_ns(), name=name, media_type=media_type, data=data
        )

    def stats(self) -> RecorderStats:
        return RecorderStats(self._cycles, self._messages, self._json_bytes, tuple(self._write_us))

    def close(self) -> None:
        """Write the last grid, the summary and the index; the file is then complete."""
        if self._closed:
            return
        try:
            self._log(self._encoder.final())
        finally:
            self._closed = True
            for channel in self._channels.values():
                channel.close()
            self._writer.close()

    # -- internals ------------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._closed:
            raise RecordingError(f"the recording {self.path} is closed: open a new Recorder")

    def _log(self, messages: list[Message]) -> None:
        encode = self._json.encode
        channels = self._channels
        for topic, ns, msg in messages:
            payload = encode(msg)
            channels[topic].log(payload, log_time=ns)
            self._json_bytes += len(payload)
        self._messages += len(messages)
