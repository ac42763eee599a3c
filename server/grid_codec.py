"""Certainty grid on the wire: full frames and deltas of changed cells, as binary.

A binary websocket frame (and the REST grid body's headers) carry:

    [u32 little-endian header length][UTF-8 JSON header][payload]

Header: ``{"type": "grid_full" | "grid_delta", "shape": [rows, cols], "dtype": "uint8",
"cell_m", "origin_xy_m": [x, y], "limit", "count"}``. Cell values are the grid's counters
rounded to ``uint8`` (the grid saturates at ``limit`` <= 255). Row ``i`` runs along world y,
column ``j`` along world x; ``origin_xy_m`` is the lower-left corner of cell (0, 0).

- ``grid_full`` payload: ``rows * cols`` bytes, row-major.
- ``grid_delta`` payload: ``count`` little-endian ``uint32`` flat indices, then ``count``
  ``uint8`` values. A delta is only valid against the previous frame with the same origin;
  when the origin moves (the grid recentred) a full frame is sent instead.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from server import _quantise_kernel

__all__ = ["GridFrame", "decode_frame", "encode_delta", "encode_full", "quantise"]

U8Array = npt.NDArray[np.uint8]


@dataclass(frozen=True, slots=True)
class GridFrame:
    """A quantised grid and where it lies in the world."""

    cells: U8Array
    origin_xy_m: tuple[float, float]
    cell_m: float
    limit: float


def quantise(cells: npt.NDArray[np.float64]) -> U8Array:
    """Each cell rounded to the nearest integer (half to even) and clamped to 0..255.

    With numba one compiled pass that lets go of the interpreter lock
    (:mod:`server._quantise_kernel`); otherwise ``np.maximum``/``np.minimum`` in place
    rather than ``np.clip`` (the same values at an eighth of the time)."""
    if _quantise_kernel.COMPILED is not None and cells.flags.c_contiguous:
        out = np.empty(cells.shape, dtype=np.uint8)
        _quantise_kernel.COMPILED(cells, out)
        return out
    rounded = np.rint(cells)
    np.maximum(rounded, 0.0, out=rounded)
    np.minimum(rounded, 255.0, out=rounded)
    return rounded.astype(np.uint8)


def _pack(header: dict[str, object], payload: bytes) -> bytes:
    raw = json.dumps(header, separators=(",", ":")).encode()
    return struct.pack("<I", len(raw)) + raw + payload


def _header(kind: str, frame: GridFrame, count: int) -> dict[str, object]:
    return {
        "type": kind,
        "shape": list(frame.cells.shape),
        "dtype": "uint8",
        "cell_m": frame.cell_m,
        "origin_xy_m": list(frame.origin_xy_m),
        "limit": frame.limit,
        "count": count,
    }


def encode_full(frame: GridFrame) -> bytes:
    cells = np.ascontiguousarray(frame.cells)
    return _pack(_header("grid_full", frame, int(cells.size)), cells.tobytes())


def encode_delta(previous: GridFrame | None, frame: GridFrame) -> bytes | None:
    """The cheapest frame taking ``previous`` to ``frame``; ``None`` when nothing changed."""
    if (
        previous is None
        or previous.origin_xy_m != frame.origin_xy_m
        or previous.cells.shape != frame.cells.shape
    ):
        return encode_full(frame)
    changed = np.flatnonzero(previous.cells.ravel() != frame.cells.ravel()).astype("<u4")
    if changed.size == 0:
        return None
    if changed.size * 5 >= frame.cells.size:
        return encode_full(frame)
    values = frame.cells.ravel()[changed]
    return _pack(
        _header("grid_delta", frame, int(changed.size)), changed.tobytes() + values.tobytes()
    )


def decode_frame(data: bytes, previous: GridFrame | None) -> GridFrame:
    """Apply a binary grid frame (full, or a delta on ``previous``); used by clients/tests."""
    (n,) = struct.unpack_from("<I", data, 0)
    header = json.loads(data[4 : 4 + n])
    payload = memoryview(data)[4 + n :]
    shape = tuple(int(s) for s in header["shape"])
    origin = (float(header["origin_xy_m"][0]), float(header["origin_xy_m"][1]))
    if header["type"] == "grid_full":
        cells = np.frombuffer(payload, dtype=np.uint8).reshape(shape).copy()
    elif header["type"] == "grid_delta":
        if previous is None or previous.origin_xy_m != origin:
            raise ValueError("a grid delta needs the previous frame with the same origin")
        count = int(header["count"])
        idx = np.frombuffer(payload[: 4 * count], dtype="<u4")
        vals = np.frombuffer(payload[4 * count : 5 * count], dtype=np.uint8)
        cells = previous.cells.copy()
        cells.ravel()[idx] = vals
    else:
        raise ValueError(f"not a grid frame: type {header['type']!r}")
    return GridFrame(cells, origin, float(header["cell_m"]), float(header["limit"]))
