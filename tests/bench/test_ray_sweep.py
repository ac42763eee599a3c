"""Episodes run as Ray tasks on a local 2-CPU cluster give the process pool's results."""

from __future__ import annotations

from pathlib import Path

import pytest

from core.bench.runner import attach_references, make_jobs, run_jobs
from core.maps import load_map

MAPS_DIR = Path(__file__).resolve().parents[2] / "maps"


def _comparable(doc: dict[str, object]) -> dict[str, object]:
    # Step times are wall-clock measurements; everything else is determined by the job.
    return {k: v for k, v in doc.items() if k != "step_time_us"}


def test_ray_results_match_the_process_pool_for_the_same_seeds():
    ray = pytest.importorskip("ray", reason="ray not installed (pip install '.[cluster]')")
    m = load_map(MAPS_DIR / "cluttered.json")
    jobs = attach_references(make_jobs([m], ["p3at"], ["bbfh", "crbc"], ["thesis"], 2, 15.0))
    local = run_jobs(jobs, workers=2)
    seen: list[str] = []
    try:
        remote = run_jobs(
            jobs, workers=2, progress=lambda r: seen.append(r.controller), ray_address="auto"
        )
    finally:
        ray.shutdown()
    assert len(seen) == len(jobs)
    assert [_comparable(r.to_json()) for r in remote] == [_comparable(r.to_json()) for r in local]
    # The noisy seeds differ from one another, so matching is not trivially true.
    assert local[0].to_json()["path_length_m"] != local[1].to_json()["path_length_m"]
