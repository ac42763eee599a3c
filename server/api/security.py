"""Protections every request goes through (threat model: docs/security.md).

- :func:`token_matches`: the token check, in constant time (``hmac.compare_digest`` on
  SHA-256 digests, so neither the content nor the length of the token leaks through
  timing); an empty expected token matches nothing.
- :class:`HostCheck`: 400 for a request (HTTP, or a websocket's handshake) whose ``Host``
  header is not one of ``Settings.allowed_hosts`` (any port): a web page on another site
  whose name it rebinds to 127.0.0.1 (DNS rebinding) would otherwise read what a loopback
  viewer reads without the token.
- :class:`SecurityHeaders`: ``X-Content-Type-Options: nosniff``, ``Referrer-Policy:
  no-referrer``, ``X-Frame-Options: SAMEORIGIN`` and a Content-Security-Policy on every
  HTTP answer (:func:`security_headers`; a refused websocket handshake's too). The
  console's policy allows only its own scripts and styles, its own websocket and frames of
  its own origin (the 3D view at ``/view3d/``); the API docs (``/docs``, ``/redoc``) load
  Swagger UI / ReDoc from their CDN with an inline starter script, and viser's client at
  ``/view3d/`` is one inline script with WebAssembly, so those two get policies that allow
  what they need and still forbid framing elsewhere.
- :class:`BodyLimit`: a request body over ``Settings.max_upload_mb`` gets 413 before it is
  read: at once when its ``Content-Length`` says so, or as soon as a streamed (chunked)
  body passes the limit, so at most the limit is ever held in memory.
- :class:`RateLimiter`: a token bucket per client address (the lease endpoints use it).
- :func:`install_security`: the middleware above, CORS only when ``Settings.cors_origins``
  lists origins (closed by default: no CORS headers at all), and the answer to an
  unhandled exception: a 500 in the one error shape, with the security headers (Starlette
  answers it outside every middleware) and without the traceback, which goes to the log.
- :func:`presented_token`: where a request's token is read from, in order: the
  ``Authorization: Bearer T`` header (scripts, the Python client), the :data:`TOKEN_COOKIE`
  cookie (the browser console: ``/?token=T`` sets it and redirects to ``/``, so the token
  leaves the address bar and never appears in a URL the page requests), then ``?token=T``
  (older scripts).
"""

from __future__ import annotations

import hashlib
import hmac
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from fastapi import FastAPI, Request, Response
from fastapi.middleware.cors import CORSMiddleware
from starlette.datastructures import Headers, MutableHeaders
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from server.api.responses import error_response
from server.settings import Settings, is_loopback, normalise_host

__all__ = [
    "CONSOLE_CSP",
    "DOCS_CSP",
    "TOKEN_COOKIE",
    "VIEW3D_CSP",
    "BodyLimit",
    "HostCheck",
    "PayloadTooLarge",
    "RateLimiter",
    "SecurityHeaders",
    "host_name",
    "install_security",
    "max_upload_bytes",
    "may_watch",
    "presented_token",
    "security_headers",
    "set_token_cookie",
    "token_matches",
]

MIB = 1024 * 1024
TOKEN_COOKIE = "nfnav_token"


def set_token_cookie(response: Response, token: str) -> None:
    """Give the browser the token as :data:`TOKEN_COOKIE`: HttpOnly (no script reads it),
    SameSite=Strict (no other site's page sends it), for the whole console."""
    response.set_cookie(TOKEN_COOKIE, token, httponly=True, samesite="strict", path="/")


def may_watch(host: str | None, token: str | None, settings: Settings) -> bool:
    """The viewing rule of REST, ``/ws`` and ``/view3d``: loopback clients always, others
    with the token. (A loopback client is a page of this machine's browser too: the
    :class:`HostCheck` keeps other sites' pages out.)"""
    return is_loopback(host) or token_matches(token, settings.token)


def presented_token(
    headers: Headers, cookies: dict[str, str], query_token: str | None
) -> str | None:
    """The token a request (or websocket handshake) presents; see the module docstring."""
    authorization = headers.get("authorization")
    if authorization and authorization[:7].lower() == "bearer ":
        return authorization[7:].strip()
    cookie = cookies.get(TOKEN_COOKIE)
    if cookie:
        return cookie
    return query_token


def token_matches(given: str | None, expected: str) -> bool:
    """True when ``given`` is the token; constant time in both contents and lengths."""
    if not expected or given is None:
        return False
    a = hashlib.sha256(given.encode("utf-8", "surrogatepass")).digest()
    b = hashlib.sha256(expected.encode("utf-8", "surrogatepass")).digest()
    return hmac.compare_digest(a, b)


CONSOLE_CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; "
    "font-src 'self'; connect-src 'self' ws: wss:; frame-src 'self'; worker-src 'self'; "
    "object-src 'none'; base-uri 'self'; form-action 'self'; frame-ancestors 'self'"
)
DOCS_CSP = (
    "default-src 'self'; script-src 'self' 'unsafe-inline' https://cdn.jsdelivr.net; "
    "style-src 'self' 'unsafe-inline' https://cdn.jsdelivr.net https://fonts.googleapis.com; "
    "font-src 'self' https://fonts.gstatic.com; img-src 'self' data: https:; "
    "worker-src 'self' blob:; connect-src 'self'; object-src 'none'; base-uri 'self'; "
    "frame-ancestors 'self'"
)
VIEW3D_CSP = "object-src 'none'; base-uri 'self'; frame-ancestors 'self'"

_DOCS_PATHS = ("/docs", "/redoc")
_VIEW3D_PREFIX = "/view3d"


def _csp_for(path: str) -> str:
    if path == _VIEW3D_PREFIX or path.startswith(_VIEW3D_PREFIX + "/"):
        return VIEW3D_CSP
    if path in _DOCS_PATHS or path.startswith("/docs/"):
        return DOCS_CSP
    return CONSOLE_CSP


def security_headers(path: str) -> dict[str, str]:
    """The headers every answer to ``path`` carries."""
    return {
        "X-Content-Type-Options": "nosniff",
        "Referrer-Policy": "no-referrer",
        "X-Frame-Options": "SAMEORIGIN",
        "Content-Security-Policy": _csp_for(path),
    }


# The start of an HTTP answer, and of one refusing a websocket handshake.
_ANSWER_STARTS = frozenset({"http.response.start", "websocket.http.response.start"})


class SecurityHeaders:
    """Adds the security headers to every HTTP answer, and to the HTTP answer refusing a
    websocket handshake (an answer's own values win)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        wanted = security_headers(str(scope.get("path", "")))

        async def send_with_headers(message: Message) -> None:
            if message["type"] in _ANSWER_STARTS:
                headers = MutableHeaders(scope=message)
                for name, value in wanted.items():
                    headers.setdefault(name, value)
            await send(message)

        await self.app(scope, receive, send_with_headers)


def host_name(header: str | None) -> str | None:
    """The name in a ``Host`` header, as :func:`server.settings.normalise_host` writes it
    (lower case, IPv6 without brackets), the port dropped; ``None`` when the header is
    missing or malformed."""
    if header is None:
        return None
    text = header.strip()
    if text.startswith("["):
        end = text.find("]")
        if end < 0:
            return None
        name, rest = text[: end + 1], text[end + 1 :]
    else:
        name, colon, port = text.partition(":")
        rest = colon + port
    if rest and not (rest[:1] == ":" and rest[1:].isdigit() and rest[1:].isascii()):
        return None
    found = normalise_host(name)
    return None if found == "*" else found


# Starlette's TestClient, and schemathesis' in-process client built like it, call the app
# from the pseudo address "testclient" with "Host: testserver". No request from the network
# has that client address (the server fills in a real one), so accepting the pair opens
# nothing to a browser.
_IN_PROCESS_CLIENT = ("testclient", "testserver")


class HostCheck:
    """400 for an HTTP request or websocket handshake whose ``Host`` is not an allowed name
    (``allowed`` as in ``Settings.allowed_hosts``; ``*`` allows any)."""

    def __init__(self, app: ASGIApp, allowed: Iterable[str]) -> None:
        self.app = app
        self.allowed = tuple(allowed)
        self.any = "*" in self.allowed

    def _refusal(self, header: str | None, name: str | None) -> str:
        names = ", ".join(self.allowed)
        if header is None:
            return (
                "the request has no Host header: send the name you reach the console by, "
                f"e.g. 'Host: 127.0.0.1:8000' (allowed: {names})"
            )
        if name is None:
            shown = header if len(header) <= 80 else header[:77] + "..."
            return (
                f"the Host header {shown!r} is not a host name with an optional port: send "
                f"the name you reach the console by (allowed: {names})"
            )
        return (
            f"host {name!r} is not a name of this console (allowed: {names}); a page of "
            "another site must not reach it by rebinding its name to this machine. If you "
            f"reach the console by {name!r}, start it with --allowed-hosts {name} (or "
            "NFNAV_ALLOWED_HOSTS)"
        )

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if self.any or scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        header = Headers(scope=scope).get("host")
        name = host_name(header)
        client = scope.get("client") or ("", 0)
        if name in self.allowed or (str(client[0]), name) == _IN_PROCESS_CLIENT:
            await self.app(scope, receive, send)
            return
        detail = self._refusal(header, name)
        if scope["type"] == "websocket" and "websocket.http.response" not in scope.get(
            "extensions", {}
        ):
            # A server that cannot answer a handshake with HTTP: close it (403 on the wire).
            await receive()
            await send({"type": "websocket.close", "code": 1008, "reason": "host not allowed"})
            return
        await error_response(400, detail)(scope, receive, send)


def max_upload_bytes(settings: Settings) -> int:
    return int(settings.max_upload_mb * MIB)


class PayloadTooLarge(StarletteHTTPException):
    """Raised while a body is read, as soon as it passes the limit (answered with 413)."""

    def __init__(self, detail: str) -> None:
        super().__init__(status_code=413, detail=detail)


def _content_length(scope: Scope) -> int | None:
    raw = Headers(scope=scope).get("content-length")
    if raw is None:
        return None
    try:
        return int(raw)
    except ValueError:
        return None


class BodyLimit:
    """413 for a request body over ``max_bytes``, before it is read into memory."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    def _detail(self, size: str) -> str:
        return (
            f"the request body is {size}, over this server's limit of {self.max_bytes} bytes "
            f"({self.max_bytes / MIB:g} MiB): send a smaller file, or start the server with a "
            "larger NFNAV_MAX_UPLOAD_MB"
        )

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = _content_length(scope)
        if declared is not None and declared > self.max_bytes:
            response = error_response(
                413, self._detail(f"{declared} bytes"), headers={"Connection": "close"}
            )
            await response(scope, receive, send)
            return
        received = 0
        started = False

        async def counted_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    raise PayloadTooLarge(self._detail(f"more than {self.max_bytes} bytes"))
            return message

        async def watched_send(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, counted_receive, watched_send)
        except PayloadTooLarge as exc:
            if started:
                raise
            response = error_response(413, str(exc.detail), headers={"Connection": "close"})
            await response(scope, receive, send)


@dataclass(slots=True)
class _Bucket:
    tokens: float
    stamp_s: float


class RateLimiter:
    """A token bucket per key: ``burst`` requests at once, refilled at ``rate_per_s``.

    ``clock`` (monotonic seconds) is a parameter so that a test can step time itself.
    At most ``max_keys`` buckets are kept: past that, full buckets (keys quiet long enough
    to have refilled) are forgotten first, then the stalest.
    """

    def __init__(
        self,
        rate_per_s: float,
        burst: int,
        clock: Callable[[], float] = time.monotonic,
        max_keys: int = 4096,
    ) -> None:
        if not (rate_per_s > 0.0 and burst >= 1):
            raise ValueError("rate_per_s must be > 0 and burst >= 1")
        self.rate_per_s = rate_per_s
        self.burst = burst
        self.clock = clock
        self.max_keys = max_keys
        self._buckets: dict[str, _Bucket] = {}

    def __len__(self) -> int:
        """How many addresses have a bucket."""
        return len(self._buckets)

    def take(self, key: str) -> float:
        """Spend one request of ``key``: 0.0 when allowed, else the seconds to wait."""
        now_s = self.clock()
        bucket = self._buckets.get(key)
        if bucket is None:
            self._prune(now_s)
            bucket = self._buckets[key] = _Bucket(float(self.burst), now_s)
        else:
            elapsed_s = max(0.0, now_s - bucket.stamp_s)
            bucket.tokens = min(float(self.burst), bucket.tokens + elapsed_s * self.rate_per_s)
            bucket.stamp_s = now_s
        if bucket.tokens >= 1.0:
            bucket.tokens -= 1.0
            return 0.0
        return (1.0 - bucket.tokens) / self.rate_per_s

    def _prune(self, now_s: float) -> None:
        if len(self._buckets) < self.max_keys:
            return
        refill_s = self.burst / self.rate_per_s
        for key in [k for k, b in self._buckets.items() if now_s - b.stamp_s >= refill_s]:
            del self._buckets[key]
        while len(self._buckets) >= self.max_keys:
            del self._buckets[min(self._buckets, key=lambda k: self._buckets[k].stamp_s)]


def install_security(app: FastAPI, settings: Settings) -> None:
    """The protections, on any app: from the inside out the body limit, CORS (only with
    ``settings.cors_origins``), the Host check, then the security headers outermost, so that
    every answer (400s of the Host check, 413s and CORS preflights included) carries them;
    and the answer to an unhandled exception, which Starlette gives outside all of these
    (:func:`_server_error`)."""
    app.add_exception_handler(Exception, _server_error)
    app.add_middleware(BodyLimit, max_bytes=max_upload_bytes(settings))
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=list(settings.cors_origins),
            allow_methods=["GET", "POST", "PUT", "DELETE"],
            allow_headers=["Authorization", "Content-Type", "X-Nfnav-Client"],
            expose_headers=[
                "Retry-After",
                "X-Grid-Shape",
                "X-Grid-Dtype",
                "X-Grid-Cell-M",
                "X-Grid-Origin-M",
                "X-Grid-Limit",
            ],
            allow_credentials=False,
        )
    app.add_middleware(HostCheck, allowed=settings.allowed_hosts)
    app.add_middleware(SecurityHeaders)


async def _server_error(request: Request, _exc: Exception) -> Response:
    """The 500 of an exception no handler took: the one error shape and the security headers
    (this answer leaves through Starlette's outermost layer, past every middleware). The
    traceback is not in it: Starlette raises the exception on to the server, which logs it."""
    path = request.url.path
    shown = path if len(path) <= 80 else path[:77] + "..."
    return error_response(
        500,
        f"the server failed while answering {request.method} {shown}; its log says why. Try "
        "again, and report it if it happens again",
        headers=security_headers(path),
    )
