"""The server's exception tree, translated to HTTP answers once (in :mod:`server.app`).

    SessionError            a request the session cannot honour (HTTP 409 by default)
    ├── NotAllowedError     the action conflicts with the current mode or run state (409)
    ├── NotFoundError       no such map, obstacle or resource (404)
    └── InvalidInputError   the body is well-formed but its values are unusable (422)
    ControlDenied           missing token or another client holds the lease (401/403/409)
    └── RateLimited         too many requests from one address (429, with Retry-After)

Every message says what to change. :mod:`server.api.responses` turns them, and FastAPI's
own errors (validation, unknown paths, oversized bodies), into one answer,
``{"type": "error", "detail": "..."}``, and declares it per route in the OpenAPI.
"""

from __future__ import annotations

__all__ = [
    "ControlDenied",
    "InvalidInputError",
    "NotAllowedError",
    "NotFoundError",
    "RateLimited",
    "SessionError",
]


class SessionError(Exception):
    status_code = 409


class NotAllowedError(SessionError):
    status_code = 409


class NotFoundError(SessionError):
    status_code = 404


class InvalidInputError(SessionError):
    status_code = 422


class ControlDenied(Exception):
    def __init__(self, message: str, status_code: int = 403) -> None:
        super().__init__(message)
        self.status_code = status_code


class RateLimited(ControlDenied):
    """Too many requests; ``retry_after_s`` is when the next one would be accepted."""

    def __init__(self, message: str, retry_after_s: float) -> None:
        super().__init__(message, status_code=429)
        self.retry_after_s = retry_after_s
