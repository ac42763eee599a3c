"""Certainty grid (thesis 3.3.2, VFF-style histogram grid).

Layout: a global window of ``global_cells`` x ``global_cells`` counters of ``cell_m`` metres,
row ``i`` along world y, column ``j`` along world x, anchored in the world at
``origin_xy_m`` (the lower-left corner of cell (0, 0)). The active window is the
``active_cells`` x ``active_cells`` block centred on the robot's cell.

One update per sonar reading: only the cell on the beam's axis at the measured range is
incremented, saturating at ``limit`` (eq 3.11). Readings beyond ``max_update_range_m`` are
ignored. The thesis carried the sub-cell remainder of the robot's motion by hand so that the
grid did not drift; here the grid is anchored in the world and the robot's cell is derived
from its pose every step, which keeps the remainder exactly. When the robot's cell is
``recentre_cells`` or more from the centre, the content shifts by a whole number of cells
and the anchor moves with it (the thesis's "semi-dynamic" window).

Decay (off by default, for fidelity) lowers every active-window cell by ``decay_per_s`` per
second, so obstacles that moved away fade.

Clearing along the beam (``clear_decrement`` > 0; 0 is the thesis's grid, which never
decrements) lowers the cells on the beam's axis between the sonar and
``clear_margin_m`` short of the echo, as Borenstein's HIMM does: a reading says that space
is free. Without it, every noisy short reading leaves a phantom obstacle for ever.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.nav._grid_kernel import COMPILED, warm_up
from core.types import FloatArray


@dataclass(frozen=True, slots=True)
class GridParams:
    cell_m: float = 0.1
    global_cells: int = 401
    active_cells: int = 33
    limit: float = 4.0
    max_update_range_m: float = 3.3
    recentre_cells: int = 173
    decay_per_s: float = 0.0
    clear_decrement: float = 0.0
    clear_margin_m: float = 0.2

    def __post_init__(self) -> None:
        if self.global_cells % 2 == 0 or self.active_cells % 2 == 0:
            raise ValueError("grid sizes must be odd so that a centre cell exists")
        if self.active_cells >= self.global_cells:
            raise ValueError("the active window must be smaller than the global window")
        if self.recentre_cells > self.global_cells // 2 - self.active_cells // 2:
            raise ValueError("recentre_cells too large: the active window would leave the grid")


class CertaintyGrid:
    """The histogram grid; see the module docstring for layout and conventions."""

    def __init__(self, params: GridParams | None = None, *, compiled: bool = True) -> None:
        self.params = params or GridParams()
        #: Use the compiled sweep (numba) when it is available.
        self.compiled = compiled
        n = self.params.global_cells
        self.cells: FloatArray = np.zeros((n, n), dtype=np.float64)
        self.origin_xy_m = (0.0, 0.0)
        self.recentres = 0
        self._centre = n // 2
        p = self.params
        # Samples along a beam, 0.75 cell apart so that no cell on the axis is skipped by
        # more than a corner.
        self._clear_samples_cells = np.arange(0.5, p.max_update_range_m / p.cell_m, 0.75)
        if compiled:
            warm_up()  # here, not in the first control cycle

    def reset(self, x_m: float, y_m: float) -> None:
        """Clear the grid and put the robot at the centre of the centre cell."""
        self.cells.fill(0.0)
        half = (self._centre + 0.5) * self.params.cell_m
        self.origin_xy_m = (x_m - half, y_m - half)
        self.recentres = 0

    def cell_of(self, x_m: float, y_m: float) -> tuple[int, int]:
        """(row, column) of the cell containing a world point (may lie outside the grid)."""
        w = self.params.cell_m
        return (
            math.floor((y_m - self.origin_xy_m[1]) / w),
            math.floor((x_m - self.origin_xy_m[0]) / w),
        )

    def cell_centre(self, row: int, col: int) -> tuple[float, float]:
        w = self.params.cell_m
        return (self.origin_xy_m[0] + (col + 0.5) * w, self.origin_xy_m[1] + (row + 0.5) * w)

    def follow(self, x_m: float, y_m: float) -> None:
        """Recentre the global window when the robot has moved far from its centre."""
        row, col = self.cell_of(x_m, y_m)
        d_row, d_col = row - self._centre, col - self._centre
        if max(abs(d_row), abs(d_col)) < self.params.recentre_cells:
            return
        self.cells = _shift(self.cells, d_row, d_col)
        w = self.params.cell_m
        self.origin_xy_m = (self.origin_xy_m[0] + d_col * w, self.origin_xy_m[1] + d_row * w)
        self.recentres += 1

    def add_hits(self, hits_x_m: FloatArray, hits_y_m: FloatArray) -> int:
        """Increment the cells under the given hit points (saturating); returns cells touched."""
        if hits_x_m.size == 0:
            return 0
        inv_w = 1.0 / self.params.cell_m
        cols = np.floor((hits_x_m - self.origin_xy_m[0]) * inv_w).astype(np.intp)
        rows = np.floor((hits_y_m - self.origin_xy_m[1]) * inv_w).astype(np.intp)
        n = self.params.global_cells
        inside = (rows >= 0) & (rows < n) & (cols >= 0) & (cols < n)
        if not inside.all():
            rows, cols = rows[inside], cols[inside]
        flat = rows * n + cols
        cells = self.cells.reshape(-1)
        if len(set(flat.tolist())) == flat.size:
            cells[flat] = np.minimum(cells[flat] + 1.0, self.params.limit)
        else:
            # A cell hit by two beams in one sweep counts twice, as sequential updates would.
            np.add.at(cells, flat, 1.0)
            cells[flat] = np.minimum(cells[flat], self.params.limit)
        return int(flat.size)

    def clear_beams(
        self,
        origins_x_m: FloatArray,
        origins_y_m: FloatArray,
        cos_heading: FloatArray,
        sin_heading: FloatArray,
        ranges_m: FloatArray,
    ) -> None:
        """Lower the cells along each beam's axis up to ``clear_margin_m`` before its echo.

        Beams start at the sonar origins and point along (cos_heading, sin_heading).
        """
        p = self.params
        if p.clear_decrement <= 0.0 or origins_x_m.size == 0:
            return
        inv_w = 1.0 / p.cell_m
        reach_cells = (np.minimum(ranges_m, p.max_update_range_m) - p.clear_margin_m) * inv_w
        t = self._clear_samples_cells
        along = t[None, :] <= reach_cells[:, None]
        ox = (origins_x_m - self.origin_xy_m[0]) * inv_w
        oy = (origins_y_m - self.origin_xy_m[1]) * inv_w
        cols = (ox[:, None] + t[None, :] * cos_heading[:, None])[along].astype(np.intp)
        rows = (oy[:, None] + t[None, :] * sin_heading[:, None])[along].astype(np.intp)
        # Beams near the grid's edge are clipped onto it: an edge cell lies far outside the
        # active window (the window recentres first), so lowering it changes no force.
        n = p.global_cells
        # ufuncs directly: np.clip's Python wrapper costs more than the work here.
        np.minimum(cols, n - 1, out=cols)
        np.maximum(cols, 0, out=cols)
        np.minimum(rows, n - 1, out=rows)
        np.maximum(rows, 0, out=rows)
        flat = rows * n + cols
        cells = self.cells.reshape(-1)
        # Repeated indices read the same old value and write the same new one: each
        # cell on any beam is lowered once per sweep.
        cells[flat] = np.maximum(cells[flat] - p.clear_decrement, 0.0)

    def sweep(
        self,
        origins_x_m: FloatArray,
        origins_y_m: FloatArray,
        cos_heading: FloatArray,
        sin_heading: FloatArray,
        ranges_m: FloatArray,
        min_range_m: float,
    ) -> int:
        """One sonar sweep: :meth:`clear_beams`, then :meth:`add_hits` at the echoes in
        [``min_range_m``, ``max_update_range_m``]; returns the cells incremented.

        Runs the compiled loop of :mod:`core.nav._grid_kernel` when numba is installed and
        ``compiled`` is set (same result, several times faster), numpy otherwise.
        """
        p = self.params
        if self.compiled and COMPILED is not None:
            return COMPILED(
                self.cells,
                self.origin_xy_m[0],
                self.origin_xy_m[1],
                1.0 / p.cell_m,
                origins_x_m,
                origins_y_m,
                cos_heading,
                sin_heading,
                ranges_m,
                self._clear_samples_cells,
                p.max_update_range_m,
                p.clear_margin_m,
                p.clear_decrement,
                min_range_m,
                p.limit,
            )
        self.clear_beams(origins_x_m, origins_y_m, cos_heading, sin_heading, ranges_m)
        r = ranges_m
        hit = (r <= p.max_update_range_m) & (r >= min_range_m)
        if not hit.any():
            return 0
        return self.add_hits(
            origins_x_m[hit] + r[hit] * cos_heading[hit],
            origins_y_m[hit] + r[hit] * sin_heading[hit],
        )

    def decay(self, x_m: float, y_m: float, dt_s: float) -> None:
        if self.params.decay_per_s <= 0.0 or dt_s <= 0.0:
            return
        window = self.active_window_view(x_m, y_m)
        np.maximum(window - self.params.decay_per_s * dt_s, 0.0, out=window)

    def active_window_view(self, x_m: float, y_m: float) -> FloatArray:
        """A writable view of the active window around the robot (rows along y)."""
        row, col = self.cell_of(x_m, y_m)
        h = self.params.active_cells // 2
        n = self.params.global_cells
        row = min(max(row, h), n - 1 - h)
        col = min(max(col, h), n - 1 - h)
        return self.cells[row - h : row + h + 1, col - h : col + h + 1]

    def active_window(self, x_m: float, y_m: float) -> FloatArray:
        return self.active_window_view(x_m, y_m).copy()


def _shift(cells: FloatArray, d_row: int, d_col: int) -> FloatArray:
    """Content moved so that cell (d_row, d_col) off-centre becomes the centre; new cells 0."""
    n = cells.shape[0]
    out = np.zeros_like(cells)
    src_r0, dst_r0 = max(d_row, 0), max(-d_row, 0)
    src_c0, dst_c0 = max(d_col, 0), max(-d_col, 0)
    rows = n - abs(d_row)
    cols = n - abs(d_col)
    if rows > 0 and cols > 0:
        out[dst_r0 : dst_r0 + rows, dst_c0 : dst_c0 + cols] = cells[
            src_r0 : src_r0 + rows, src_c0 : src_c0 + cols
        ]
    return out
