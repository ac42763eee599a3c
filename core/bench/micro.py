"""Small timings the console depends on, as numbers (``nfnav bench --profile`` prints them).

- ``fuzzy_evaluate_one_us``: one evaluation of each BBFH network with
  :meth:`core.fuzzy.network.TSNetwork.evaluate_one` (the navigator's per-step call), the
  median of ``repeats`` runs of ``number`` calls, in µs;
- ``bitmap_import_s``: importing the 809 x 689 Stage bitmap of the shipped autolab world
  (:func:`core.maps.import_stage_bitmap`), the median of ``repeats`` imports, in s (null when
  the data folder is not there).

These are measurements, not pass/fail checks: the tests check what the functions return,
the benchmarks how fast.
"""

from __future__ import annotations

import functools
import statistics
import time
import timeit

from core.fuzzy.io import load_network
from core.nav.params import load_bbfh_params

__all__ = ["micro_timings"]


def _evaluate_one_us(repeats: int, number: int) -> dict[str, float]:
    files = load_bbfh_params().behaviour_files
    out: dict[str, float] = {}
    for name, path in files.items():
        net = load_network(path)
        x = tuple(0.1 * (k + 1) for k in range(net.n_inputs))
        call = functools.partial(net.evaluate_one, x)
        runs = timeit.repeat(call, number=number, repeat=repeats)
        out[name] = round(statistics.median(runs) / number * 1e6, 2)
    return out


def _bitmap_import_s(repeats: int) -> float | None:
    from core.datasets import data_dir
    from core.maps import import_stage_bitmap

    try:
        image = data_dir("worlds") / "autolab.png"
    except FileNotFoundError:
        return None
    if not image.is_file():
        return None
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        import_stage_bitmap(image, size_m=(20.0, 20.0))
        times.append(time.perf_counter() - t0)
    return round(statistics.median(times), 4)


def micro_timings(repeats: int = 5, number: int = 200) -> dict[str, object]:
    """The timings of the module docstring."""
    return {
        "fuzzy_evaluate_one_us": _evaluate_one_us(repeats, number),
        "bitmap_import_s": _bitmap_import_s(repeats),
    }
