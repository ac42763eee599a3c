"""The client's exception tree.

    NfnavError                  anything this client raises on purpose
    ├── ApiError                the server answered with a non-2xx status
    │   ├── ClientRequestError  4xx: the request must change
    │   │   ├── AuthError           401 / 403: the token is missing or wrong
    │   │   ├── NotFoundError       404: no such map, obstacle or resource
    │   │   ├── ConflictError       409: the lease, the mode or a stale version is in the way
    │   │   ├── InvalidInputError   400 / 422: the values are unusable
    │   │   ├── PayloadTooLargeError 413: the upload is over the server's limit
    │   │   └── RateLimitedError    429: too many requests (``retry_after_s``)
    │   └── ServerError         5xx
    ├── ServerUnreachableError  (also a ConnectionError) nobody answered at the URL
    ├── RequestTimeoutError     (also a TimeoutError) the server did not answer in time
    ├── RunTimeoutError         (also a TimeoutError) a run did not end within the deadline
    ├── TelemetryError          the websocket was refused or broke
    │   └── TelemetryTimeoutError   (also a TimeoutError) no state came in time
    └── ProtocolError           the server's answer does not have the documented shape

``ApiError.detail`` is the server's ``detail`` string, verbatim (FastAPI's validation
errors, a list, are joined into one line as ``location: message; ...``; the parsed body
stays in ``ApiError.body``).
"""

from __future__ import annotations

__all__ = [
    "ApiError",
    "AuthError",
    "ClientRequestError",
    "ConflictError",
    "InvalidInputError",
    "NfnavError",
    "NotFoundError",
    "PayloadTooLargeError",
    "ProtocolError",
    "RateLimitedError",
    "RequestTimeoutError",
    "RunTimeoutError",
    "ServerError",
    "ServerUnreachableError",
    "TelemetryError",
    "TelemetryTimeoutError",
    "api_error",
]


class NfnavError(Exception):
    """Base of every error this client raises on purpose."""


class ApiError(NfnavError):
    """A non-2xx answer: ``status_code``, the server's ``detail``, the request that failed."""

    def __init__(
        self, status_code: int, detail: str, *, method: str, url: str, body: object = None
    ) -> None:
        super().__init__(f"{method} {url} -> {status_code}: {detail}")
        self.status_code = status_code
        self.detail = detail
        self.method = method
        self.url = url
        self.body = body


class ClientRequestError(ApiError):
    """4xx: the request must change (the detail says how)."""


class AuthError(ClientRequestError):
    """401 / 403: give the token printed by ``nfnav serve``."""


class NotFoundError(ClientRequestError):
    """404: no such map, obstacle or resource."""


class ConflictError(ClientRequestError):
    """409: another client holds the lease, the mode or run state forbids it, or a stale
    version was written."""


class InvalidInputError(ClientRequestError):
    """400 / 422: the body is well-formed JSON but its values are unusable."""


class PayloadTooLargeError(ClientRequestError):
    """413: the body is over the server's upload limit (``NFNAV_MAX_UPLOAD_MB``)."""


class RateLimitedError(ClientRequestError):
    """429: too many requests from this address; ``retry_after_s`` from ``Retry-After``."""

    retry_after_s: float | None = None


class ServerError(ApiError):
    """5xx: the server failed."""


class ServerUnreachableError(NfnavError, ConnectionError):
    """Nobody answered at the URL (the message names it)."""

    def __init__(self, url: str, reason: str) -> None:
        super().__init__(f"cannot reach the nfnav server at {url}: {reason}")
        self.url = url


class RequestTimeoutError(NfnavError, TimeoutError):
    """The server accepted the connection but did not answer in time."""

    def __init__(self, url: str, timeout_s: float) -> None:
        super().__init__(f"the nfnav server at {url} did not answer within {timeout_s:g} s")
        self.url = url
        self.timeout_s = timeout_s


class RunTimeoutError(NfnavError, TimeoutError):
    """A run did not end within the wall-clock deadline (the message says where it was)."""


class TelemetryError(NfnavError):
    """The telemetry websocket was refused or failed."""


class TelemetryTimeoutError(TelemetryError, TimeoutError):
    """No new state arrived in time (an idle session publishes nothing new)."""


class ProtocolError(NfnavError):
    """The server answered 2xx with a body that does not match the documented schema."""


_BY_STATUS: dict[int, type[ApiError]] = {
    400: InvalidInputError,
    401: AuthError,
    403: AuthError,
    404: NotFoundError,
    409: ConflictError,
    413: PayloadTooLargeError,
    422: InvalidInputError,
    429: RateLimitedError,
}


def _detail_text(detail: object) -> str:
    if isinstance(detail, str):
        return detail
    if isinstance(detail, list):
        parts = []
        for item in detail:
            if isinstance(item, dict):
                loc = ".".join(str(p) for p in item.get("loc", ()))
                msg = str(item.get("msg", item))
                parts.append(f"{loc}: {msg}" if loc else msg)
            else:
                parts.append(str(item))
        return "; ".join(parts)
    return str(detail)


def api_error(
    status_code: int,
    body: object,
    text: str,
    *,
    method: str,
    url: str,
    retry_after: str | None = None,
) -> ApiError:
    """The :class:`ApiError` subclass for ``status_code``, with the body's ``detail``."""
    if isinstance(body, dict) and "detail" in body:
        detail = _detail_text(body["detail"])
    else:
        detail = text.strip() or f"HTTP {status_code}"
    if status_code in _BY_STATUS:
        cls = _BY_STATUS[status_code]
    elif 400 <= status_code < 500:
        cls = ClientRequestError
    elif status_code >= 500:
        cls = ServerError
    else:
        cls = ApiError
    err = cls(status_code, detail, method=method, url=url, body=body)
    if isinstance(err, RateLimitedError) and retry_after is not None:
        try:
            err.retry_after_s = float(retry_after)
        except ValueError:
            err.retry_after_s = None
    return err
