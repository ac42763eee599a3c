"""The server's exception tree, translated to HTTP answers once (in :mod:`server.app`).

    SessionError            a request the session cannot honour (HTTP 409 by default)
    ├── NotAllowedError     the action conflicts with the current mode or run state (409)
    ├── NotFoundError       no such map, obstacle or resource (404)
    └── InvalidInputError   the body is well-formed but its values are unusable (422)
    ControlDenied           missing token or another client holds the lease (401/403/409)

Every message says what to change.
"""

from __future__ import annotations

__all__ = [
    "ControlDenied",
    "InvalidInputError",
    "NotAllowedError",
    "NotFoundError",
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
