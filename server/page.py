"""The console page: the built web app at ``/``, and the sign-in that keeps the token out
of URLs.

``nfnav serve`` prints ``http://HOST:PORT/?token=T``. Opening it answers ``303 See Other``
to the same page without ``token`` (other query parameters kept), with the token set as
an HttpOnly, SameSite=Strict cookie when it is right (:func:`set_token_cookie`); a wrong
token just leaves no cookie, and the page then watches without acting (loopback) or is
refused (other machines). So the token leaves the address bar, the history and every URL
the page requests afterwards (REST, the websocket, the 3D view): they carry the cookie.
``/phone`` (the phone-as-IMU page, :mod:`server.phone`) signs in the same way.
"""

from __future__ import annotations

from pathlib import Path
from urllib.parse import urlencode

from fastapi import FastAPI, Request, Response
from fastapi.responses import FileResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles

from server.api.security import set_token_cookie, token_matches
from server.settings import Settings

__all__ = ["mount_page"]


def mount_page(app: FastAPI, web_dir: Path, settings: Settings) -> None:
    """Serve ``web_dir`` (the built web app) at ``/`` with the sign-in redirect."""

    @app.get("/", include_in_schema=False)
    async def page(request: Request) -> Response:
        token = request.query_params.get("token")
        if token is None:
            return FileResponse(web_dir / "index.html", media_type="text/html")
        rest = [(k, v) for k, v in request.query_params.multi_items() if k != "token"]
        response = RedirectResponse("/" + (f"?{urlencode(rest)}" if rest else ""), 303)
        if token_matches(token, settings.token):
            set_token_cookie(response, token)
        return response

    @app.get("/phone", include_in_schema=False)
    async def phone_page(request: Request) -> Response:
        """The phone's page (``serve --hub phone``; server/phone.py), with the same sign-in."""
        token = request.query_params.get("token")
        if token is None:
            return FileResponse(web_dir / "phone.html", media_type="text/html")
        response = RedirectResponse("/phone", 303)
        if token_matches(token, settings.token):
            set_token_cookie(response, token)
        return response

    app.mount("/", StaticFiles(directory=web_dir, html=True), name="web")
