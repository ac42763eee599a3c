from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from server.grid_codec import GridFrame, decode_frame, encode_delta, encode_full, quantise


def frame(cells: np.ndarray, origin: tuple[float, float] = (0.0, 0.0)) -> GridFrame:
    return GridFrame(cells.astype(np.uint8), origin, 0.1, 4.0)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    changes=st.integers(0, 60),
    shape=st.tuples(st.integers(1, 30), st.integers(1, 30)),
)
def test_delta_round_trip(seed: int, changes: int, shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(seed)
    a = frame(rng.integers(0, 5, size=shape))
    b_cells = a.cells.copy()
    idx = rng.integers(0, b_cells.size, size=changes)
    b_cells.ravel()[idx] = rng.integers(0, 5, size=changes)
    b = frame(b_cells)
    data = encode_delta(a, b)
    if np.array_equal(a.cells, b.cells):
        assert data is None
        return
    assert data is not None
    out = decode_frame(data, decode_frame(encode_full(a), None))
    assert np.array_equal(out.cells, b.cells)


def test_small_change_is_small_and_recentre_sends_full() -> None:
    a = frame(np.zeros((401, 401)))
    cells = a.cells.copy()
    cells[200, 190:200] = 3
    data = encode_delta(a, frame(cells))
    assert data is not None and len(data) < 300
    moved = encode_delta(a, frame(cells, origin=(1.0, 0.0)))
    assert moved is not None and len(moved) > 401 * 401
    assert decode_frame(moved, None).origin_xy_m == (1.0, 0.0)


@settings(max_examples=200)
@given(
    values=st.lists(
        st.one_of(
            st.floats(-1e3, 1e3),
            st.sampled_from([0.5, 1.5, 2.5, 254.5, 255.5, -0.5, math.inf, -math.inf]),
        ),
        min_size=1,
        max_size=64,
    )
)
def test_the_compiled_quantisation_equals_numpys(values: list[float]) -> None:
    from server import _quantise_kernel

    cells = np.array(values, dtype=np.float64).reshape(1, -1)
    expected = np.minimum(np.maximum(np.rint(cells), 0.0), 255.0).astype(np.uint8)
    got = quantise(cells)
    assert got.dtype == np.uint8 and got.shape == cells.shape
    np.testing.assert_array_equal(got, expected)
    if _quantise_kernel.COMPILED is not None:  # the numpy path when numba is missing
        out = np.empty(cells.shape, dtype=np.uint8)
        _quantise_kernel.quantise_into(cells, out)  # the same loop run by the interpreter
        np.testing.assert_array_equal(out, expected)
