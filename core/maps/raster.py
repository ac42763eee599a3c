"""Turn an occupancy raster into a few axis-aligned rectangles.

The raster is a boolean array indexed ``[row, column]`` (row 0 first, however the caller's
image is oriented). Each row is cut into maximal runs of occupied cells; a run that repeats
with exactly the same columns in the next row extends the rectangle above it, any other run
starts a new one. This is not the minimum rectangle cover (that is NP-hard in general), but it
is exact (the rectangles tile the occupied cells without overlap), linear in the number of runs
and gives few rectangles for the walls and blocks of floor plans.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["merge_rectangles"]

CellRect = tuple[int, int, int, int]
"""``(row0, row1, col0, col1)``: the cells ``row0 <= r < row1``, ``col0 <= c < col1``."""


def merge_rectangles(occupied: npt.NDArray[np.bool_]) -> list[CellRect]:
    """Rectangles ``(row0, row1, col0, col1)`` (half-open) that tile the occupied cells.

    Ordered by the row where each rectangle starts, then by column.
    """
    if occupied.ndim != 2:
        raise ValueError(f"occupancy raster must be 2-D, got shape {occupied.shape}")
    n_rows = occupied.shape[0]
    padded = np.zeros((n_rows, occupied.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = occupied
    step = np.diff(padded, axis=1)
    # np.nonzero walks row-major, so the k-th run start and the k-th run end pair up.
    start_rows, start_cols = np.nonzero(step == 1)
    _, end_cols = np.nonzero(step == -1)
    row_splits = np.searchsorted(start_rows, np.arange(n_rows + 1))

    done: list[CellRect] = []
    open_runs: dict[tuple[int, int], int] = {}  # (col0, col1) -> row where it started
    for r in range(n_rows + 1):
        if r < n_rows:
            lo, hi = int(row_splits[r]), int(row_splits[r + 1])
            runs = set(zip(start_cols[lo:hi].tolist(), end_cols[lo:hi].tolist(), strict=True))
        else:
            runs = set()  # one row past the end closes everything still open
        for run in [run for run in open_runs if run not in runs]:
            done.append((open_runs.pop(run), r, run[0], run[1]))
        for run in runs:
            if run not in open_runs:
                open_runs[run] = r
    done.sort(key=lambda rect: (rect[0], rect[2]))
    return done
