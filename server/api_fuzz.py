"""Fuzz the REST API from its own OpenAPI document (schemathesis, in process).

    python -m server.api_fuzz [--examples N] [--seed S] [--json]

Every operation of a fresh app (the simulator, a temporary maps folder) gets ``N``
generated requests per generation mode (``positive``: valid by the schema; ``negative``:
invalid on purpose) and per caller: with the token (``Authorization: Bearer``) and
without it. Each answer is checked by schemathesis' ``not_a_server_error``,
``status_code_conformance``, ``content_type_conformance`` and
``response_schema_conformance``: no 5xx, and every status code, content type and body is
one the OpenAPI declares. A stateful pass follows the document's links (create a map ->
load it -> start the run). The run prints ``{operations, requests, failures_by_check}``
(and, with ``--json``, one JSON object); the exit status is 1 when a check failed.

Generation is seeded (``--seed``, Hypothesis' database off), so a run is repeatable up to
the timing of the simulator's control loop, which runs meanwhile as it does in
``nfnav serve``. Needs the ``dev`` extra (``pip install nfnav[dev]``: schemathesis).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fastapi import FastAPI

if TYPE_CHECKING:
    from hypothesis import settings as HypothesisSettings

__all__ = [
    "TOKEN",
    "FuzzReport",
    "fuzz_app",
    "fuzz_operations",
    "fuzz_stateful",
    "main",
    "make_fuzz_app",
]

TOKEN = "fuzz-token"
MODES = ("positive", "negative")


@dataclass
class FuzzReport:
    """What a fuzz run did: counts, and the first message of each failing check."""

    operations: int = 0
    requests: int = 0
    by_status: Counter[int] = field(default_factory=Counter)
    failures_by_check: Counter[str] = field(default_factory=Counter)
    first_failures: dict[str, str] = field(default_factory=dict)
    elapsed_s: float = 0.0

    def merge(self, other: FuzzReport) -> None:
        self.operations = max(self.operations, other.operations)
        self.requests += other.requests
        self.by_status.update(other.by_status)
        self.failures_by_check.update(other.failures_by_check)
        for key, text in other.first_failures.items():
            self.first_failures.setdefault(key, text)
        self.elapsed_s += other.elapsed_s

    @property
    def failures(self) -> int:
        return sum(self.failures_by_check.values())

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["by_status"] = {str(k): v for k, v in sorted(self.by_status.items())}
        out["failures_by_check"] = dict(sorted(self.failures_by_check.items()))
        out["elapsed_s"] = round(self.elapsed_s, 2)
        return out


def make_fuzz_app(maps_dir: Path, **flags: object) -> FastAPI:
    """A real app as ``nfnav serve`` builds it (simulator, token :data:`TOKEN`), with the
    lease rate limit opened up so that the fuzzer reaches the lease logic behind it."""
    from server.app import create_app
    from server.settings import load_settings

    base: dict[str, object] = {
        "token": TOKEN,
        "speed": "max",
        "maps_dir": str(maps_dir),
        # Recordings the fuzzer starts stay beside its maps (not in a temporary folder).
        "record_dir": str(maps_dir / "recordings"),
        "lease_rate_per_s": 1e6,
        "lease_burst": 1_000_000,
    }
    base.update(flags)
    return create_app(load_settings(base, {}))


def _checks() -> list[Callable[..., Any]]:
    from schemathesis.checks import not_a_server_error
    from schemathesis.specs.openapi.checks import (
        content_type_conformance,
        response_schema_conformance,
        status_code_conformance,
    )

    return [
        not_a_server_error,
        status_code_conformance,
        content_type_conformance,
        response_schema_conformance,
    ]


def _headers(token: str | None) -> dict[str, str]:
    return {} if token is None else {"Authorization": f"Bearer {token}"}


def _first_line(exc: BaseException) -> str:
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return " | ".join(lines[:8])[:600]


def _call_and_check(case: Any, token: str | None, report: FuzzReport, label: str) -> None:
    """One request and the four checks, each counted on its own."""
    from schemathesis.core.failures import FailureGroup

    try:
        response = case.call(headers=_headers(token))
    except Exception as exc:  # the app raised: a server error by another name
        report.requests += 1
        report.failures_by_check["not_a_server_error"] += 1
        report.first_failures.setdefault(f"not_a_server_error {label}", _first_line(exc))
        return
    report.requests += 1
    report.by_status[response.status_code] += 1
    for check in _checks():
        try:
            case.validate_response(response, checks=[check], headers=_headers(token))
        except FailureGroup as exc:
            report.failures_by_check[check.__name__] += 1
            report.first_failures.setdefault(f"{check.__name__} {label}", _first_line(exc))


def _settings(examples: int) -> HypothesisSettings:
    from hypothesis import HealthCheck, Phase, settings

    return settings(
        max_examples=examples,
        deadline=None,
        database=None,
        derandomize=False,
        phases=[Phase.explicit, Phase.generate],
        suppress_health_check=list(HealthCheck),
        print_blob=False,
    )


@contextmanager
def _serving(app: FastAPI) -> Iterator[Any]:
    """The app's schema, with the app's lifespan (the session's control loop) running.

    schemathesis starts the lifespan on the one event loop its in-process client sends
    every request through, as uvicorn has one loop for both; a second client with its own
    loop would run the control loop beside the requests in another thread, a race that
    ``nfnav serve`` never has. The lifespan ends when the block does."""
    import schemathesis
    from schemathesis.python.asgi import shutdown_lifespans

    try:
        yield schemathesis.openapi.from_asgi("/openapi.json", app)
    finally:
        shutdown_lifespans()


def _one_operation(
    strategy: Any, label: str, token: str | None, report: FuzzReport, examples: int, seed: int
) -> None:
    from hypothesis import given
    from hypothesis import seed as seeded

    @seeded(seed)
    @_settings(examples)
    @given(case=strategy)
    def run(case: Any) -> None:
        _call_and_check(case, token, report, label)

    run()


def fuzz_operations(
    schema: Any,
    examples: int,
    token: str | None,
    seed: int = 0,
    modes: tuple[str, ...] = MODES,
    only: Callable[[str], bool] | None = None,
) -> FuzzReport:
    """``examples`` requests per operation and mode, as a caller with ``token`` (or none)."""
    from schemathesis import GenerationMode

    report = FuzzReport()
    start_s = time.monotonic()
    for result in schema.get_all_operations():
        operation = result.ok()
        if only is not None and not only(operation.label):
            continue
        report.operations += 1
        for mode in modes:
            strategy = operation.as_strategy(generation_mode=GenerationMode(mode))
            label = f"{operation.label} ({mode}, {'token' if token else 'no token'})"

            _one_operation(strategy, label, token, report, examples, seed)
    report.elapsed_s = time.monotonic() - start_s
    return report


def fuzz_stateful(schema: Any, steps: int, token: str | None, seed: int = 0) -> FuzzReport:
    """Follow the OpenAPI links (create a map -> load it -> start the run) for ``steps``
    scenarios of a few calls each; every answer gets the same four checks."""
    from hypothesis import seed as seeded
    from hypothesis.stateful import run_state_machine_as_test
    from schemathesis.core.failures import FailureGroup

    report = FuzzReport()
    start_s = time.monotonic()
    checks = _checks()
    base = schema.as_state_machine()

    class Machine(base):  # type: ignore[misc,valid-type]
        def get_call_kwargs(self, case: Any) -> dict[str, Any]:
            return {"headers": _headers(token)}

        def validate_response(self, response: Any, case: Any, **kwargs: Any) -> None:
            report.requests += 1
            report.by_status[response.status_code] += 1
            for check in checks:
                try:
                    case.validate_response(response, checks=[check], headers=_headers(token))
                except FailureGroup as exc:
                    report.failures_by_check[check.__name__] += 1
                    report.first_failures.setdefault(
                        f"{check.__name__} {case.operation.label} (stateful)", _first_line(exc)
                    )

    settings = _settings(steps)
    settings = type(settings)(settings, stateful_step_count=6)
    try:
        run_state_machine_as_test(seeded(seed)(Machine), settings=settings)
    except Exception as exc:  # the app raised during a scenario
        report.failures_by_check["not_a_server_error"] += 1
        report.first_failures.setdefault("not_a_server_error (stateful)", _first_line(exc))
    report.operations = len(list(schema.get_all_operations()))
    report.elapsed_s = time.monotonic() - start_s
    return report


def fuzz_app(examples: int, seed: int = 0, stateful_steps: int | None = None) -> FuzzReport:
    """A full run on a fresh app: every operation, both modes, with and without the token,
    then the stateful pass (``stateful_steps`` scenarios, default ``examples``)."""
    report = FuzzReport()
    with tempfile.TemporaryDirectory(prefix="nfnav-fuzz-") as tmp:
        app = make_fuzz_app(Path(tmp))
        with _serving(app) as schema:
            for token in (TOKEN, None):
                report.merge(fuzz_operations(schema, examples, token, seed))
            steps = examples if stateful_steps is None else stateful_steps
            if steps > 0:
                report.merge(fuzz_stateful(schema, steps, TOKEN, seed))
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m server.api_fuzz",
        description="Fuzz the REST API from its OpenAPI document and count what breaks it.",
    )
    parser.add_argument(
        "--examples", type=int, default=100, help="requests per operation, mode and caller"
    )
    parser.add_argument("--stateful", type=int, help="stateful scenarios (default: --examples)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print exactly one JSON object")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if args.examples < 1:
        parser.error("--examples: give at least 1")
    try:
        import schemathesis  # noqa: F401
    except ImportError:
        print("server.api_fuzz needs schemathesis: pip install 'nfnav[dev]'", file=sys.stderr)
        return 2
    report = fuzz_app(args.examples, args.seed, args.stateful)
    summary = {
        "operations": report.operations,
        "requests": report.requests,
        "failures_by_check": dict(sorted(report.failures_by_check.items())),
    }
    if args.json:
        print(json.dumps(report.as_dict(), sort_keys=True))
    else:
        print(json.dumps(summary))
        print(f"status codes: {dict(sorted(report.by_status.items()))}")
        for key, text in sorted(report.first_failures.items()):
            print(f"- {key}: {text}")
        print(f"{report.elapsed_s:.1f} s")
    return 1 if report.failures else 0


if __name__ == "__main__":
    sys.exit(main())
