"""Turn an occupancy raster into a few axis-aligned rectangles.

The raster is a boolean array indexed ``[row, column]`` (row 0 first, however the caller's
image is oriented). Each row is cut into maximal runs of occupied cells; a run that repeats
with exactly the same columns in the next row extends the rectangle above it, any other run
starts a new one. This is not the minimum rectangle cover (that is NP-hard in general), but it
is exact (the rectangles tile the occupied cells without overlap), linear in the number of runs
and gives few rectangles for the walls and blocks of floor plans.

:func:`merge_cells` gives the same rectangles for a sparse set of cells (their row and
column indices), in memory proportional to the cells rather than to their bounding box: a
lattice of points far apart needs no giant raster.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["merge_cells", "merge_rectangles"]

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


def merge_cells(rows: npt.NDArray[np.int64], cols: npt.NDArray[np.int64]) -> list[CellRect]:
    """:func:`merge_rectangles` of the raster whose occupied cells are ``(rows[k], cols[k])``
    (indices >= 0, repeats allowed), without building the raster."""
    if rows.shape != cols.shape or rows.ndim != 1:
        raise ValueError(f"rows and cols must be 1-D and alike, got {rows.shape}, {cols.shape}")
    if rows.size == 0:
        return []
    cells = np.unique(np.stack([rows, cols], axis=1), axis=0)  # sorted by row, then column
    r, c = cells[:, 0], cells[:, 1]
    starts_run = np.ones(len(cells), dtype=np.bool_)
    starts_run[1:] = (r[1:] != r[:-1]) | (c[1:] != c[:-1] + 1)
    first = np.flatnonzero(starts_run)
    last = np.append(first[1:], len(cells)) - 1
    run_rows = r[first].tolist()
    run_c0 = c[first].tolist()
    run_c1 = (c[last] + 1).tolist()

    done: list[CellRect] = []
    open_runs: dict[tuple[int, int], int] = {}  # (col0, col1) -> row where it started
    k = 0
    previous = None
    while k < len(run_rows):
        row = run_rows[k]
        runs = set()
        while k < len(run_rows) and run_rows[k] == row:
            runs.add((run_c0[k], run_c1[k]))
            k += 1
        if previous is not None and row != previous + 1:  # empty rows between: close all
            done.extend((start, previous + 1, a, b) for (a, b), start in open_runs.items())
            open_runs.clear()
        for run in [run for run in open_runs if run not in runs]:
            done.append((open_runs.pop(run), row, run[0], run[1]))
        for run in runs:
            if run not in open_runs:
                open_runs[run] = row
        previous = row
    assert previous is not None
    done.extend((start, previous + 1, a, b) for (a, b), start in open_runs.items())
    done.sort(key=lambda rect: (rect[0], rect[2]))
    return done
