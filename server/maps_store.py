"""Maps the server can offer: the built-in worlds (read-only) and a writable folder.

Names are file stems (``cluttered`` -> ``maps/cluttered.json``). Writes go to the user
folder only, always as validated nfnav JSON (``save_map_json``, which replaces the file
atomically: a crash mid-save leaves the previous version); a user map may shadow a
built-in one of the same name. Uploaded images are refused unread when their header
declares more than ``max_pixels`` pixels.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

from core.maps import (
    DEFAULT_MAX_PIXELS,
    SUPPORTED_SUFFIXES,
    Map,
    MapFormatError,
    load_map,
    load_map_json,
    save_map_json,
)
from server.errors import InvalidInputError, NotAllowedError, NotFoundError

__all__ = ["MapStore"]

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


def check_name(name: str) -> str:
    if not _NAME.match(name) or name.endswith(".json"):
        raise InvalidInputError(
            f"map name {name!r}: use 1-64 letters, digits, '_', '-' or '.', without a suffix"
        )
    return name


class MapStore:
    def __init__(
        self, builtin_dir: Path, user_dir: Path | None, *, max_pixels: int = DEFAULT_MAX_PIXELS
    ) -> None:
        self.builtin_dir = builtin_dir
        self.user_dir = user_dir
        self.max_pixels = max_pixels

    def _user_path(self, name: str) -> Path | None:
        if self.user_dir is None:
            return None
        return self.user_dir / f"{check_name(name)}.json"

    def names(self) -> list[tuple[str, bool]]:
        """(name, builtin) of every map, user maps shadowing built-in ones."""
        found: dict[str, bool] = {p.stem: True for p in self.builtin_dir.glob("*.json")}
        if self.user_dir is not None and self.user_dir.is_dir():
            found.update({p.stem: False for p in self.user_dir.glob("*.json")})
        return sorted(found.items())

    def get(self, name: str) -> tuple[Map, bool]:
        check_name(name)
        user = self._user_path(name)
        try:
            if user is not None and user.is_file():
                return load_map_json(user), False
            builtin = self.builtin_dir / f"{name}.json"
            if builtin.is_file():
                return load_map_json(builtin), True
        except MapFormatError as exc:
            raise InvalidInputError(str(exc)) from exc
        raise NotFoundError(f"no map named {name!r}: GET /api/maps lists them")

    def exists(self, name: str) -> bool:
        return any(n == name for n, _b in self.names())

    def put(self, name: str, world_map: Map, *, create: bool) -> None:
        path = self._user_path(name)
        if path is None:
            raise NotAllowedError(
                "this server has no writable maps folder: start it with --maps-dir DIR"
            )
        if create and self.exists(name):
            raise NotAllowedError(f"map {name!r} exists: replace it with PUT /api/maps/{name}")
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            save_map_json(world_map, path)
        except MapFormatError as exc:
            raise InvalidInputError(str(exc)) from exc

    def delete(self, name: str) -> None:
        path = self._user_path(name)
        if path is None or not path.is_file():
            if (self.builtin_dir / f"{check_name(name)}.json").is_file():
                raise NotAllowedError(f"map {name!r} is built in and cannot be deleted")
            raise NotFoundError(f"no map named {name!r}: GET /api/maps lists them")
        path.unlink()

    def parse_upload(
        self,
        data: bytes,
        suffix: str,
        name: str,
        size_m: tuple[float, float] | None,
        resolution_m: float | None,
    ) -> Map:
        """Read an uploaded file of any supported format (chosen by ``suffix``)."""
        suffix = suffix if suffix.startswith(".") else f".{suffix}"
        if suffix.lower() not in SUPPORTED_SUFFIXES:
            raise InvalidInputError(
                f"format {suffix!r}: give one of {', '.join(sorted(SUPPORTED_SUFFIXES))}"
            )
        if suffix.lower() in (".yaml", ".yml"):
            raise InvalidInputError(
                "a ROS map YAML refers to an image file beside it: import the image "
                "(.pgm/.png with a resolution) instead"
            )
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / f"{check_name(name)}{suffix.lower()}"
            path.write_bytes(data)
            try:
                return load_map(
                    path,
                    size_m=size_m,
                    resolution_m=resolution_m,
                    name=name,
                    max_pixels=self.max_pixels,
                )
            except MapFormatError as exc:
                raise InvalidInputError(str(exc)) from exc
