"""Benchmark episodes as Ray tasks (the optional ``cluster`` extra).

Each job becomes one task running the same :func:`core.bench.runner.run_job` as the process
pool, so a sweep's results do not depend on where its episodes ran. Results are returned in
job order; ``progress`` is called as tasks finish (in completion order).

``address="auto"`` joins a running local cluster, else starts one with ``num_cpus`` CPUs;
any other address is passed to ``ray.init``. Workers find this package through
``PYTHONPATH`` (set in the job's runtime environment to the checkout's root).
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

__all__ = ["ray_available", "run_jobs_ray"]

J = TypeVar("J")
R = TypeVar("R")

_ROOT = str(Path(__file__).resolve().parents[2])


def ray_available() -> bool:
    try:
        importlib.import_module("ray")
    except ImportError:
        return False
    return True


def _init(ray: Any, address: str, num_cpus: int) -> None:
    if ray.is_initialized():
        return
    paths = [_ROOT, *filter(None, os.environ.get("PYTHONPATH", "").split(os.pathsep))]
    runtime_env = {"env_vars": {"PYTHONPATH": os.pathsep.join(paths)}}
    if address == "auto":
        try:
            ray.init(address="auto", runtime_env=runtime_env, log_to_driver=False)
            return
        except (ConnectionError, RuntimeError):
            pass  # no cluster running: start a local one below
        ray.init(
            num_cpus=num_cpus,
            runtime_env=runtime_env,
            include_dashboard=False,
            log_to_driver=False,
        )
        return
    ray.init(address=address, runtime_env=runtime_env, log_to_driver=False)


def run_jobs_ray(
    jobs: Sequence[J],
    fn: Callable[[J], R],
    address: str,
    num_cpus: int,
    progress: Callable[[R], None] | None = None,
) -> list[R]:
    """``[fn(job) for job in jobs]`` computed as Ray tasks; see the module docstring."""
    try:
        ray = importlib.import_module("ray")
    except ImportError as exc:
        raise RuntimeError("--ray needs Ray: pip install '.[cluster]'") from exc
    _init(ray, address, num_cpus)
    task = ray.remote(fn)
    refs = [task.remote(job) for job in jobs]
    order = {ref: i for i, ref in enumerate(refs)}
    results: list[R | None] = [None] * len(refs)
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        for ref in done:
            res: R = ray.get(ref)
            results[order[ref]] = res
            if progress:
                progress(res)
    return [r for r in results if r is not None]
