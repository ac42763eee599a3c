"""The control lease: one controlling client at a time, any number of viewers.

A client names itself with the ``X-Nfnav-Client`` header, and may give a name to show
(``POST /api/lease {"name": ...}``); both are shown to every viewer and written to logs, so
the API refuses them (422) unless they fit :data:`server.schemas.DISPLAY_NAME_PATTERN`: at
most 64 characters, one line, no control characters. ``acquire``
succeeds when the lease is free or already the caller's; ``take_over`` moves it and
records a notice for the previous holder (it appears in the published state's ``lease``
field, which every websocket client receives). The lease carries no timeout: the holder
releases it, or another token holder takes it over.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

__all__ = ["Lease"]


@dataclass(slots=True)
class Lease:
    holder: str | None = None
    holder_name: str = ""
    since_unix_s: float = 0.0
    version: int = 0
    notice: str = ""

    def acquire(self, client: str, name: str) -> bool:
        if self.holder not in (None, client):
            return False
        if self.holder != client:
            self.version += 1
            self.notice = f"{name or client} took control"
        self.holder, self.holder_name, self.since_unix_s = client, name or client, time.time()
        return True

    def take_over(self, client: str, name: str) -> str | None:
        previous = self.holder
        if previous not in (None, client):
            self.notice = f"control was taken over from {self.holder_name} by {name or client}"
            self.version += 1
        self.holder, self.holder_name, self.since_unix_s = client, name or client, time.time()
        return previous

    def release(self, client: str) -> bool:
        if self.holder != client:
            return False
        self.notice = f"{self.holder_name} released control"
        self.holder, self.holder_name = None, ""
        self.version += 1
        return True

    def allows(self, client: str | None) -> bool:
        return self.holder is None or self.holder == client

    def as_json(self) -> dict[str, object]:
        return {
            "holder": self.holder,
            "holder_name": self.holder_name,
            "version": self.version,
            "notice": self.notice,
        }
