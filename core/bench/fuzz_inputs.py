"""Seeded generators of hostile inputs for the map importers, the codecs and the websocket.

Every generator takes a :class:`random.Random` (so a run is reproducible from its seed, and
hypothesis can drive the same generators through ``st.randoms()``) and returns bytes or a
:class:`FileCase`. Three kinds of input, mixed by :func:`importer_case`:

- ``valid``: a well-formed file generated from the random source (every importer must read
  it);
- ``mutated``: a valid file changed the way the format can break: byte flips, cuts and
  splices, and structure-aware edits (JSON values replaced at a random path, PNG chunks
  rewritten with a correct CRC so the decoder gets past the checksum, PGM header numbers,
  YAML fields, ARIA tokens and lines);
- ``random``: bytes with no structure at all.

Sizes are bounded (:data:`MAX_INPUT_BYTES`) so that no input can take long to read; what a
bounded input may still declare (a 60000 x 60000 PNG, a lattice spanning a light year) is
exactly what the importers have to refuse.
"""

from __future__ import annotations

import io
import json
import math
import random
import struct
import zlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from PIL import Image

__all__ = [
    "IMPORTERS",
    "MAX_INPUT_BYTES",
    "FileCase",
    "aria_text",
    "importer_case",
    "json_map_document",
    "mutate_bytes",
    "pgm_image",
    "png_image",
    "ros_yaml",
    "ws_message",
]

MAX_INPUT_BYTES = 256 * 1024
"""No generated file is longer than this."""

IMPORTERS = ("json", "stage", "ros", "aria")
"""The importer targets, by the name :func:`importer_case` takes."""


@dataclass(frozen=True, slots=True)
class FileCase:
    """Files to write into an empty folder, the one to import and the importer's options."""

    files: dict[str, bytes]
    entry: str
    kind: str  # valid | mutated | random
    options: dict[str, Any] = field(default_factory=dict)


# ----------------------------------------------------------------------------- primitives

_INTERESTING_INTS = (0, 1, -1, 2, 127, 128, 255, 256, 32767, 65535, 65536, 2**31 - 1, 2**31)
_INTERESTING_FLOATS = (0.0, -0.0, 1e-300, 5e-324, 1e300, 1.7e308, -1e308, 0.5, 1e15, -1e15)
_INTERESTING_TEXT = (
    "",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e400",
    "-1e400",
    "9" * 5000,
    "0x10",
    "1_000",
    "\u2028",
    "\x00",
    '"',
    "'",
    "\\",
    "é",
    "\ud7ff",
)


def _pick(rng: random.Random, items: tuple[Any, ...] | list[Any]) -> Any:
    return items[rng.randrange(len(items))]


def _random_bytes(rng: random.Random, max_len: int) -> bytes:
    return rng.randbytes(rng.randrange(max_len + 1))


def _number_text(rng: random.Random) -> str:
    """A number as text, often a nasty one."""
    roll = rng.random()
    if roll < 0.4:
        return str(_pick(rng, _INTERESTING_INTS) * rng.choice((1, -1)))
    if roll < 0.7:
        return repr(_pick(rng, _INTERESTING_FLOATS))
    if roll < 0.85:
        return str(_pick(rng, _INTERESTING_TEXT))
    return f"{rng.uniform(-1e6, 1e6):.{rng.randrange(8)}f}"


def mutate_bytes(rng: random.Random, data: bytes, rounds: int | None = None) -> bytes:
    """``data`` with a few random byte-level edits (flip, set, insert, delete, cut, dup)."""
    out = bytearray(data)
    for _ in range(rounds if rounds is not None else rng.randint(1, 4)):
        op = rng.randrange(7)
        n = len(out)
        if op == 0 and n:  # flip a bit
            i = rng.randrange(n)
            out[i] ^= 1 << rng.randrange(8)
        elif op == 1 and n:  # set a byte to an interesting value
            out[rng.randrange(n)] = _pick(rng, (0x00, 0xFF, 0x7F, 0x80, 0x0A, 0x20, 0x2D))
        elif op == 2:  # insert random bytes
            i = rng.randrange(n + 1)
            out[i:i] = rng.randbytes(rng.randint(1, 16))
        elif op == 3 and n:  # delete a range
            i = rng.randrange(n)
            del out[i : i + rng.randint(1, 32)]
        elif op == 4 and n:  # truncate
            del out[rng.randrange(n) :]
        elif op == 5 and n:  # duplicate a chunk
            i = rng.randrange(n)
            chunk = out[i : i + rng.randint(1, 64)]
            j = rng.randrange(n + 1)
            out[j:j] = chunk
        elif n:  # overwrite with a number in text
            i = rng.randrange(n)
            text = _number_text(rng).encode("utf-8", "surrogatepass")[:64]
            out[i : i + len(text)] = text
    return bytes(out[:MAX_INPUT_BYTES])


# ----------------------------------------------------------------------------- JSON maps


def _xy(rng: random.Random, lo: float, hi: float) -> list[float]:
    return [round(rng.uniform(lo, hi), 3), round(rng.uniform(lo, hi), 3)]


def json_map_document(rng: random.Random) -> dict[str, Any]:
    """A valid nfnav JSON map document (obstacles in the upper half, places in the lower)."""
    size = rng.choice((4.0, 10.0, 25.0))
    obstacles: list[dict[str, Any]] = []
    for k in range(rng.randrange(8)):
        x0, y0 = rng.uniform(0.0, size - 1.0), rng.uniform(size / 2, size - 1.0)
        w, h = rng.uniform(0.1, 0.9), rng.uniform(0.1, 0.9)
        kind = rng.randrange(4)
        if kind == 0:
            ob: dict[str, Any] = {"type": "rectangle", "min": [x0, y0], "max": [x0 + w, y0 + h]}
        elif kind == 1:
            ob = {"type": "polygon", "points": [[x0, y0], [x0 + w, y0], [x0 + w / 2, y0 + h]]}
        elif kind == 2:
            ob = {"type": "polyline", "points": [[x0, y0], [x0 + w, y0 + h]], "thickness_m": 0.1}
        else:
            ob = {"type": "circle", "center": [x0 + 0.5, y0 + 0.5], "radius_m": w / 2}
        if rng.random() < 0.5:
            ob["id"] = f"o{k}"
        obstacles.append(ob)
    starts = [
        {"name": f"s{k}", "x": p[0], "y": p[1], "heading_deg": rng.uniform(-180, 180)}
        for k, p in enumerate(_xy(rng, 0.1, size / 2 - 0.1) for _ in range(rng.randrange(3)))
    ]
    goals = [
        {"name": f"g{k}", "x": p[0], "y": p[1]}
        for k, p in enumerate(_xy(rng, 0.1, size / 2 - 0.1) for _ in range(rng.randrange(3)))
    ]
    doc: dict[str, Any] = {
        "format": "nfnav-map",
        "version": 1,
        "name": rng.choice(("fuzz", "room", "a b", "é")),
        "bounds": {"xmin": 0.0, "ymin": 0.0, "xmax": size, "ymax": size},
        "obstacles": obstacles,
        "starts": starts,
        "goals": goals,
    }
    if starts and goals and rng.random() < 0.5:
        doc["scenarios"] = [{"start": starts[0]["name"], "goal": goals[0]["name"]}]
    if rng.random() < 0.3:
        ap = _xy(rng, 0.0, size)
        doc["access_points"] = [{"name": "ap", "x": ap[0], "y": ap[1], "gamma": 2.0}]
    if rng.random() < 0.3:
        doc["boundary_walls"] = rng.random() < 0.5
        doc["description"] = "generated"
    return doc


def _json_value(rng: random.Random, depth: int = 0) -> Any:
    """A JSON value that a field should not hold (or might)."""
    roll = rng.randrange(12)
    if roll == 0:
        return None
    if roll == 1:
        return rng.random() < 0.5
    if roll == 2:
        return _pick(rng, _INTERESTING_INTS) * rng.choice((1, -1))
    if roll == 3:
        return _pick(rng, _INTERESTING_FLOATS)
    if roll == 4:
        return _pick(rng, _INTERESTING_TEXT)
    if roll == 5:
        return "x" * rng.choice((1, 100, 10000))
    if roll == 6 and depth < 4:
        return [_json_value(rng, depth + 1) for _ in range(rng.randrange(4))]
    if roll == 7 and depth < 4:
        return {str(_json_value(rng, 9))[:10]: _json_value(rng, depth + 1) for _ in range(3)}
    if roll == 8:
        return [rng.uniform(-10, 10) for _ in range(rng.choice((1, 2, 3)))]
    if roll == 9:
        return [[rng.uniform(-10, 10), rng.uniform(-10, 10)] for _ in range(rng.randrange(6))]
    if roll == 10:
        return rng.uniform(-1e3, 1e3)
    return rng.choice(("polygon", "rectangle", "polyline", "circle", "nfnav-map", "p3at"))


def _paths(value: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(value, dict):
        for k, v in value.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            out += _paths(v, (*prefix, i))
    return out


def _mutate_tree(rng: random.Random, doc: Any) -> Any:
    """Replace, delete or add at a random place of a parsed JSON/YAML tree (in place)."""
    path = _pick(rng, _paths(doc))
    if not path:
        return _json_value(rng) if rng.random() < 0.2 else doc
    parent = doc
    for part in path[:-1]:
        parent = parent[part]
    last = path[-1]
    op = rng.randrange(4)
    if op == 0:
        parent[last] = _json_value(rng)
    elif op == 1:
        del parent[last]
    elif op == 2 and isinstance(parent, dict):
        parent[rng.choice(("extra", "heading_deg", "radius_m", "type", "id"))] = _json_value(rng)
    elif op == 2 and isinstance(parent, list):
        parent.insert(rng.randrange(len(parent) + 1), parent[last])
    else:
        target = parent[last]
        if isinstance(target, int | float) and not isinstance(target, bool):
            parent[last] = target * rng.choice((-1, 0, 1e6, 1e300, 1e-300, 1 + 1e-16))
        else:
            parent[last] = _json_value(rng)
    return doc


def _raw_json_injection(rng: random.Random, text: str) -> str:
    """Text-level edits JSON libraries choke on: huge literals, deep nesting, bad tokens."""
    tokens = ("1e999", "-1e999", "NaN", "Infinity", "9" * 5000, "[" * 3000, "{" * 3000, "\\ud800")
    token: str = _pick(rng, tokens)
    digits = [i for i, c in enumerate(text) if c.isdigit()]
    if digits and rng.random() < 0.7:
        i: int = _pick(rng, digits)
        j = i
        while j < len(text) and (text[j].isdigit() or text[j] in ".e-"):
            j += 1
        return text[:i] + token + text[j:]
    if rng.random() < 0.5:
        return token + "1" + "]" * 3000
    return text[: rng.randrange(len(text) + 1)]


def _json_case(rng: random.Random) -> tuple[bytes, str]:
    doc = json_map_document(rng)
    roll = rng.random()
    if roll < 0.15:
        return json.dumps(doc).encode(), "valid"
    if roll < 0.6:
        for _ in range(rng.randint(1, 3)):
            doc = _mutate_tree(rng, doc)
        return json.dumps(doc, allow_nan=True).encode()[:MAX_INPUT_BYTES], "mutated"
    text = json.dumps(doc, indent=rng.choice((None, 2)))
    if roll < 0.8:
        return _raw_json_injection(rng, text).encode("utf-8", "surrogatepass"), "mutated"
    if roll < 0.95:
        return mutate_bytes(rng, text.encode()), "mutated"
    return _random_bytes(rng, 512), "random"


# ----------------------------------------------------------------------------- images


def _pixels(rng: random.Random, width: int, height: int, channels: int) -> np.ndarray:
    """Light floor with a few dark blocks (so a Stage import finds obstacles)."""
    img = np.full((height, width, channels), 255, dtype=np.uint8)
    for _ in range(rng.randint(1, 4)):
        r, c = rng.randrange(height), rng.randrange(width)
        img[r : r + rng.randint(1, 5), c : c + rng.randint(1, 5)] = rng.randrange(128)
    if rng.random() < 0.3:  # some noise: many small runs
        noise = np.random.default_rng(rng.randrange(2**32)).integers(0, 256, img.shape)
        img = noise.astype(np.uint8)
    return img


def png_image(rng: random.Random) -> bytes:
    """A small valid PNG in one of the modes maps come in (grey, RGB(A), palette, 1-bit)."""
    width, height = rng.randint(1, 40), rng.randint(1, 40)
    mode = rng.choice(("L", "L", "RGB", "RGBA", "LA", "P", "1", "I;16"))
    grey = _pixels(rng, width, height, 1)[:, :, 0]
    if mode in ("L", "1", "P"):
        img = Image.fromarray(grey, mode="L")
        if mode != "L":
            img = img.convert(mode)
    elif mode == "I;16":
        img = Image.fromarray(grey.astype(np.uint16) * 257)
    else:
        img = Image.fromarray(_pixels(rng, width, height, len(mode)), mode=mode)
    out = io.BytesIO()
    img.save(out, format="PNG")
    return out.getvalue()


def pgm_image(rng: random.Random) -> bytes:
    """A small valid PGM, binary (P5) or plain (P2), 8-bit."""
    width, height = rng.randint(1, 40), rng.randint(1, 40)
    grey = _pixels(rng, width, height, 1)[:, :, 0]
    if rng.random() < 0.7:
        return f"P5\n{width} {height}\n255\n".encode() + grey.tobytes()
    rows = "\n".join(" ".join(str(v) for v in row) for row in grey)
    return f"P2\n# fuzz\n{width} {height}\n255\n{rows}\n".encode()


def _png_chunks(data: bytes) -> list[tuple[bytes, bytes]] | None:
    if not data.startswith(b"\x89PNG\r\n\x1a\n"):
        return None
    chunks = []
    pos = 8
    while pos + 8 <= len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        chunks.append((kind, data[pos + 8 : pos + 8 + length]))
        pos += 12 + length
    return chunks


def _png_from_chunks(chunks: list[tuple[bytes, bytes]]) -> bytes:
    out = bytearray(b"\x89PNG\r\n\x1a\n")
    for kind, body in chunks:
        out += struct.pack(">I", len(body)) + kind + body
        out += struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)
    return bytes(out)


def _mutate_png(rng: random.Random, data: bytes) -> bytes:
    """Structure-aware: rewrite a chunk and fix its CRC, so the decoder reads it."""
    chunks = _png_chunks(data)
    if not chunks:
        return mutate_bytes(rng, data)
    op = rng.randrange(6)
    if op <= 1:  # IHDR: width, height, depth, colour type, interlace
        i = next((k for k, (kind, _) in enumerate(chunks) if kind == b"IHDR"), None)
        if i is not None and len(chunks[i][1]) == 13:
            w, h, depth, colour, comp, filt, lace = struct.unpack(">IIBBBBB", chunks[i][1])
            which = rng.randrange(5)
            big = (0, 1, 2**31 - 1, 60000, 10**5, 2**16, rng.randrange(1, 20000))
            if which == 0:
                w = _pick(rng, big)
            elif which == 1:
                h = _pick(rng, big)
            elif which == 2:
                depth = _pick(rng, (1, 2, 4, 8, 16, 0, 3, 255))
            elif which == 3:
                colour = _pick(rng, (0, 2, 3, 4, 6, 1, 5, 7))
            else:
                lace = _pick(rng, (0, 1, 2))
            body = struct.pack(">IIBBBBB", w, h, depth, colour, comp, filt, lace)
            chunks[i] = (b"IHDR", body)
    elif op == 2:  # IDAT: random data, recompressed or raw
        i = next((k for k, (kind, _) in enumerate(chunks) if kind == b"IDAT"), None)
        if i is not None:
            raw = _random_bytes(rng, 2048)
            chunks[i] = (b"IDAT", zlib.compress(raw) if rng.random() < 0.6 else raw)
    elif op == 3:  # drop or duplicate a chunk
        i = rng.randrange(len(chunks))
        if rng.random() < 0.5:
            del chunks[i]
        else:
            chunks.insert(i, chunks[i])
    elif op == 4:  # a palette or transparency chunk of a random length
        kind = rng.choice((b"PLTE", b"tRNS", b"gAMA", b"pHYs", b"iCCP", b"zTXt"))
        chunks.insert(1, (kind, _random_bytes(rng, 64)))
    else:  # mutate a chunk body, then fix the CRC
        i = rng.randrange(len(chunks))
        chunks[i] = (chunks[i][0], mutate_bytes(rng, chunks[i][1]))
    return _png_from_chunks(chunks)


def _mutate_pgm(rng: random.Random, data: bytes) -> bytes:
    """Structure-aware: change the magic, a header number or the body's length."""
    parts = data.split(b"\n", 3) if data.startswith(b"P5") else data.split(b"\n", 4)
    if len(parts) < 3:
        return mutate_bytes(rng, data)
    header_lines = parts[:-1]
    body = parts[-1]
    op = rng.randrange(4)
    if op == 0:
        header_lines[0] = rng.choice((b"P1", b"P2", b"P3", b"P4", b"P5", b"P6", b"P7", b"P0"))
    elif op == 1:
        idx = next((k for k, line in enumerate(header_lines) if b" " in line), 1)
        numbers = header_lines[idx].split()
        j = rng.randrange(len(numbers))
        numbers[j] = _number_text(rng).encode("utf-8", "surrogatepass")[:32]
        header_lines[idx] = b" ".join(numbers)
    elif op == 2:
        header_lines[-1] = _number_text(rng).encode("utf-8", "surrogatepass")[:32]  # maxval
    else:
        body = body[: rng.randrange(len(body) + 1)] if rng.random() < 0.5 else body * 2
    return b"\n".join([*header_lines, body])[:MAX_INPUT_BYTES]


def _image_case(rng: random.Random, suffix: str) -> tuple[bytes, str]:
    data = png_image(rng) if suffix == ".png" else pgm_image(rng)
    roll = rng.random()
    if roll < 0.15:
        return data, "valid"
    if roll < 0.65:
        mutated = _mutate_png(rng, data) if suffix == ".png" else _mutate_pgm(rng, data)
        return mutated, "mutated"
    if roll < 0.9:
        return mutate_bytes(rng, data), "mutated"
    if roll < 0.95:
        return data[:8] + _random_bytes(rng, 256), "random"  # a real magic, then noise
    return _random_bytes(rng, 512), "random"


def _stage_options(rng: random.Random) -> dict[str, Any]:
    roll = rng.random()
    if roll < 0.45:
        return {"resolution_m": rng.choice((0.05, 0.1, 1.0))}
    if roll < 0.9:
        return {"size_m": (rng.uniform(1.0, 50.0), rng.uniform(1.0, 50.0))}
    bad = rng.choice((0.0, -1.0, math.inf, math.nan, 1e300, 1e-300, 5e-324))
    if rng.random() < 0.5:
        return {"resolution_m": bad}
    return {"size_m": (bad, 1.0)}


# ----------------------------------------------------------------------------- ROS YAML


def ros_yaml(rng: random.Random, image: str) -> dict[str, Any]:
    """Valid ``map_server`` metadata for ``image``."""
    meta: dict[str, Any] = {
        "image": image,
        "resolution": rng.choice((0.05, 0.1, 0.5)),
        "origin": [rng.uniform(-20, 20), rng.uniform(-20, 20), rng.choice((0.0, 0.3, -1.2))],
        "negate": rng.choice((0, 1)),
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    if rng.random() < 0.3:
        meta["mode"] = rng.choice(("trinary", "scale"))
    return meta


_YAML_NASTIES = (
    ".inf",
    "-.inf",
    ".nan",
    "1e400",
    "9" * 5000,
    "2001-02-30",
    "2001-12-14t21:59:43.10-05:00",
    "!!binary '@@@'",
    "!!python/object:os.system ''",
    "[" * 2000,
    "{a: [1, 2], a: 3}",
    "&a [*a]",
    "*nope",
    "? [1, 2]\n  : 3",
    "'unterminated",
    "0o17",
    "0x1F",
    "~",
    "[1, 2]",
    "[0, 0]",
    "[1e308, -1e308, 1e308]",
    "[.nan, 0, 0]",
    "[0, 0, .inf]",
    "[10000000000000000000000000, 0, 0]",
)


def _laughs(levels: int) -> str:
    """A billion-laughs document: nine aliases per level (cheap to parse, huge to print)."""
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    for k in range(1, levels):
        refs = ", ".join([f"*a{k - 1}"] * 9)
        lines.append(f"a{k}: &a{k} [{refs}]")
    return "\n".join(lines) + "\n"


def _yaml_text(meta: dict[str, Any]) -> str:
    lines = []
    for key, value in meta.items():
        lines.append(f"{key}: {json.dumps(value) if not isinstance(value, _Raw) else value}")
    return "\n".join(lines) + "\n"


class _Raw(str):
    """A YAML value written verbatim (not as JSON)."""


def _ros_case(rng: random.Random) -> FileCase:
    suffix = rng.choice((".pgm", ".png"))
    image_name = "floor" + suffix
    image = png_image(rng) if suffix == ".png" else pgm_image(rng)
    meta = ros_yaml(rng, image_name)
    roll = rng.random()
    kind = "valid"
    text = _yaml_text(meta)
    if 0.15 <= roll < 0.55:
        kind = "mutated"
        key = rng.choice([*meta, "extra", "mode", "negate"])
        meta[key] = _Raw(_pick(rng, _YAML_NASTIES)) if rng.random() < 0.6 else _json_value(rng)
        if key == "image" and rng.random() < 0.5:
            meta[key] = rng.choice(("/", "..", "missing.pgm", "floor.yaml", "a\x00b", "."))
        text = _yaml_text(meta)
        if rng.random() < 0.1:
            text = _laughs(rng.randint(3, 9)) + "origin: *a" + str(rng.randint(1, 2)) + "\n" + text
    elif 0.55 <= roll < 0.8:
        kind = "mutated"
        image = _mutate_png(rng, image) if suffix == ".png" else _mutate_pgm(rng, image)
    elif 0.8 <= roll < 0.93:
        kind = "mutated"
        text = mutate_bytes(rng, text.encode()).decode("latin-1")
    elif roll >= 0.93:
        kind = "random"
        return FileCase(
            {"floor.yaml": _random_bytes(rng, 512), image_name: image}, "floor.yaml", kind
        )
    yaml_bytes = text.encode("utf-8", "surrogatepass")
    if kind == "mutated" and rng.random() < 0.05:
        yaml_bytes = b"\xff\xfe" + yaml_bytes  # not UTF-8
    return FileCase(
        {"floor.yaml": yaml_bytes[:MAX_INPUT_BYTES], image_name: image}, "floor.yaml", kind
    )


# ----------------------------------------------------------------------------- ARIA .map


def aria_text(rng: random.Random) -> str:
    """A valid ARIA 2D-Map: header, cairns, LINES and DATA, in millimetres."""
    span = rng.choice((4000, 20000))
    lattice = rng.choice((20, 50, 100))
    lines = ["2D-Map", f"MinPos: {-span} {-span}", f"MaxPos: {span} {span}"]
    if rng.random() < 0.5:
        lines.append(f"Resolution: {lattice}")
    lines.append('MapInfo: GoalType Name=Waypoint "Label=Waypoint"')
    for k in range(rng.randrange(4)):
        x, y = rng.randrange(-span, span), rng.randrange(-span, span)
        kind = rng.choice(("Goal", "RobotHome", "Dock", "Waypoint", "ForbiddenArea"))
        lines.append(f'Cairn: {kind} {x} {y} {rng.randrange(-180, 180)} "" ICON "c{k}"')
    if rng.random() < 0.5:
        lines.append(f'Cairn: ForbiddenLine 0 0 0 "" ICON "" {-span} 0 {span} 0')
    if rng.random() < 0.5:
        lines.append('Cairn: Sim.BoxObstacle 100 100 30 "" ICON "" 0 0 400 300')
    lines.append("LINES")
    for _ in range(rng.randrange(12)):
        x, y = rng.randrange(-span, span), rng.randrange(-span, span)
        lines.append(f"{x} {y} {x + rng.randrange(1, 2000)} {y + rng.randrange(-500, 500)}")
    lines.append("DATA")
    step = lattice if "Resolution" in lines[3] else 20
    cx, cy = rng.randrange(-span // 2, span // 2), rng.randrange(-span // 2, span // 2)
    for _ in range(rng.randrange(60)):
        lines.append(f"{cx + step * rng.randrange(30)} {cy + step * rng.randrange(30)}")
    return "\n".join(lines) + "\n"


def _mutate_aria(rng: random.Random, text: str) -> str:
    lines = text.split("\n")
    for _ in range(rng.randint(1, 3)):
        op = rng.randrange(6)
        i = rng.randrange(len(lines))
        if op <= 1:  # one token replaced
            tokens = lines[i].split(" ")
            j = rng.randrange(len(tokens))
            tokens[j] = _number_text(rng) if rng.random() < 0.8 else rng.choice(('"', "ICON", ":"))
            lines[i] = " ".join(tokens)
        elif op == 2:
            del lines[i]
        elif op == 3:
            lines.insert(i, lines[i])
        elif op == 4:  # a section keyword or a header line in a random place
            lines.insert(
                i,
                rng.choice(
                    (
                        "LINES",
                        "DATA",
                        "Resolution: 1e-300",
                        "Resolution: -5",
                        "Resolution: 0.001",
                        "MinPos: 1e308 1e308",
                        "MaxPos: -1e308 -1e308",
                        "1e15 1e15",
                        "-1e15 -1e15",
                        "1e300 -1e300 -1e300 1e300",
                        'Cairn: Sim.BoxObstacle 0 0 1e308 "" ICON "" -1e308 0 1e308 1',
                        'Cairn: Goal 0 0 0 "" ICON',
                        'Cairn: ForbiddenLine 0 0 0 "" ICON "" 1 1 1 1',
                        "MapInfo: DockType Name=",
                        "NoColon",
                    )
                ),
            )
        else:
            lines[i] = lines[i][: rng.randrange(len(lines[i]) + 1)]
    return "\n".join(lines)


def _aria_case(rng: random.Random) -> tuple[bytes, str]:
    text = aria_text(rng)
    roll = rng.random()
    if roll < 0.15:
        return text.encode(), "valid"
    if roll < 0.7:
        return _mutate_aria(rng, text).encode("utf-8", "surrogatepass")[:MAX_INPUT_BYTES], "mutated"
    if roll < 0.9:
        return mutate_bytes(rng, text.encode()), "mutated"
    if roll < 0.95:
        return b"2D-Map\n" + _random_bytes(rng, 512), "random"
    return _random_bytes(rng, 512), "random"


# ----------------------------------------------------------------------------- dispatch


def importer_case(target: str, rng: random.Random) -> FileCase:
    """One input for importer ``target`` (one of :data:`IMPORTERS`)."""
    if target == "json":
        data, kind = _json_case(rng)
        return FileCase({"map.json": data}, "map.json", kind)
    if target == "stage":
        suffix = rng.choice((".png", ".pgm"))
        data, kind = _image_case(rng, suffix)
        return FileCase({"floor" + suffix: data}, "floor" + suffix, kind, _stage_options(rng))
    if target == "ros":
        return _ros_case(rng)
    if target == "aria":
        data, kind = _aria_case(rng)
        return FileCase({"floor.map": data}, "floor.map", kind)
    raise ValueError(f"unknown importer target {target!r}; choose one of {', '.join(IMPORTERS)}")


def ws_message(rng: random.Random) -> str | bytes:
    """A message a browser (or anything else) could send on ``/ws``."""
    roll = rng.random()
    if roll < 0.3:
        return json.dumps({"type": "ping", "t": _json_value(rng)}, allow_nan=True)
    if roll < 0.5:
        return json.dumps(_mutate_tree(rng, {"type": "ping", "t": rng.uniform(0, 1e6)}))
    if roll < 0.65:
        return _raw_json_injection(rng, json.dumps({"type": "ping", "t": 12.5}))
    if roll < 0.8:
        return json.dumps(_json_value(rng), allow_nan=True)
    if roll < 0.9:
        return _random_bytes(rng, 256)
    return _random_bytes(rng, 256).decode("latin-1")
