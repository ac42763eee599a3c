"""Error answers: one shape for every 4xx, declared per route in the OpenAPI.

Every error is :class:`~server.schemas.ErrorOut`, ``{"type": "error", "detail": "..."}``,
whose ``detail`` says what to change. That covers the server's own exceptions
(:mod:`server.errors`), FastAPI's request validation (422: the detail names each field
and what is wrong with it, in words), unknown paths and methods (404/405), an unreadable
body or a Host header that is not the console's (400), an oversized body (413, on any
route) and, from :mod:`server.api.security`, an unhandled exception (500, never declared:
it is a bug). :func:`errors` builds the ``responses=`` of a route
or router so that the OpenAPI lists exactly those answers; a route with parameters
declares 422 itself, so FastAPI never adds its own list-shaped ``HTTPValidationError``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from server.errors import ControlDenied, RateLimited, SessionError
from server.schemas import ErrorOut

__all__ = [
    "ERROR_DESCRIPTIONS",
    "error_response",
    "errors",
    "install_error_handlers",
    "validation_detail",
]

ERROR_DESCRIPTIONS: dict[int, str] = {
    400: (
        "The body could not be read (send a JSON document encoded as UTF-8), or the Host "
        "header is not a name of this console (the detail says which, and the flag that "
        "allows it)."
    ),
    401: (
        "The token is missing or wrong: send 'Authorization: Bearer T' with the token printed "
        "by 'nfnav serve' (viewing needs it only from another machine)."
    ),
    404: "No such map, obstacle or resource: the detail says where to list them.",
    409: (
        "Refused in the current state: another client holds the lease, the version you sent "
        "is stale, or the mode or run state does not allow it. The detail says what to do."
    ),
    413: (
        "The request body is larger than the server's limit (NFNAV_MAX_UPLOAD_MB): send a "
        "smaller file or raise the limit. Any request that sends a body can get it, on any "
        "route."
    ),
    422: (
        "The request does not match the schema, or its values are unusable: the detail names "
        "each field and what to change."
    ),
    429: ("Too many lease requests from this address: wait the Retry-After seconds and try again."),
}

_RETRY_AFTER = {
    "Retry-After": {
        "description": "Seconds until the next request from this address is accepted.",
        "schema": {"type": "integer", "minimum": 1},
    }
}


def errors(*codes: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` for a route or router: each code answers with :class:`ErrorOut`."""
    out: dict[int | str, dict[str, Any]] = {}
    for code in codes:
        entry: dict[str, Any] = {"model": ErrorOut, "description": ERROR_DESCRIPTIONS[code]}
        if code == 429:
            entry["headers"] = _RETRY_AFTER
        out[code] = entry
    return out


def error_response(
    status_code: int, detail: str, headers: dict[str, str] | None = None
) -> JSONResponse:
    """The one error answer: ``{"type": "error", "detail": detail}``."""
    return JSONResponse(
        ErrorOut(detail=detail).model_dump(), status_code=status_code, headers=headers
    )


_WHERE = {"body": "body field", "query": "query parameter", "path": "path parameter"}


def _where(loc: Sequence[object]) -> str:
    if not loc:
        return "the request"
    kind, rest = str(loc[0]), list(loc[1:])
    if kind == "header" and rest:
        return f"header {rest[0]}"
    if kind == "cookie" and rest:
        return f"cookie {rest[0]}"
    if not rest:
        return "the body" if kind == "body" else f"the {kind}"
    name = str(rest[0])
    for part in rest[1:]:
        name += f"[{part}]" if isinstance(part, int) else f".{part}"
    return f"{_WHERE.get(kind, kind)} {name}"


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _one(error: dict[str, Any]) -> str:
    loc = tuple(error.get("loc", ()))
    kind = str(error.get("type", ""))
    if kind == "json_invalid":
        reason = (error.get("ctx") or {}).get("error", "")
        at = f" at character {loc[1]}" if len(loc) > 1 else ""
        return f"the body is not valid JSON{at} ({reason}): send a JSON document"
    where = _where(loc)
    if kind == "missing":
        return f"{where} is required: add it"
    if kind == "extra_forbidden":
        return f"{where} is not a field of this request: remove it"
    msg = str(error.get("msg", "is invalid"))
    msg = msg[:1].lower() + msg[1:]
    given = error.get("input")
    shown = "" if given is None or isinstance(given, dict | list) else f" (got {_short(given)})"
    return f"{where}: {msg}{shown}"


def validation_detail(errors: Sequence[Any], limit: int = 6) -> str:
    """FastAPI's validation errors in words: where, what is wrong, what to change."""
    parts = [_one(e) if isinstance(e, dict) else str(e) for e in errors]
    if not parts:
        return "the request does not match the API schema: see GET /openapi.json"
    more = f"; and {len(parts) - limit} more" if len(parts) > limit else ""
    return "; ".join(parts[:limit]) + more + " (schema: GET /openapi.json)"


def _http_detail(exc: StarletteHTTPException, request: Request) -> str:
    if exc.status_code == 404 and exc.detail == "Not Found":
        return (
            f"no such path {request.url.path!r}: GET /openapi.json lists the API, / is the console"
        )
    if exc.status_code == 405:
        return f"{request.method} is not allowed on {request.url.path!r}: see GET /openapi.json"
    if exc.status_code == 400 and "parsing the body" in str(exc.detail):
        return (
            "the body could not be read: send a JSON document encoded as UTF-8 (with "
            "Content-Type: application/json)"
        )
    return str(exc.detail)


def install_error_handlers(app: FastAPI) -> None:
    """Every error of the app answers with :class:`ErrorOut` and its status code."""

    @app.exception_handler(SessionError)
    async def _session_error(_r: Request, exc: SessionError) -> JSONResponse:
        return error_response(exc.status_code, str(exc))

    @app.exception_handler(ControlDenied)
    async def _denied(_r: Request, exc: ControlDenied) -> JSONResponse:
        headers = None
        if isinstance(exc, RateLimited):
            headers = {"Retry-After": str(max(1, math.ceil(exc.retry_after_s)))}
        return error_response(exc.status_code, str(exc), headers)

    @app.exception_handler(RequestValidationError)
    async def _invalid(_r: Request, exc: RequestValidationError) -> JSONResponse:
        return error_response(422, validation_detail(exc.errors()))

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        headers = dict(exc.headers) if exc.headers else None
        return error_response(exc.status_code, _http_detail(exc, request), headers)
