"""Fuzz bench: seeded hostile inputs through every map importer and both device codecs.

    python -m core.bench.fuzz_bench [--inputs 10000] [--seed 0] [--targets json,arcos_random]
                                    [--json]

Targets and what counts:

- importers ``json``, ``stage``, ``ros``, ``aria`` (inputs from :mod:`core.bench.fuzz_inputs`,
  written to a scratch folder and read with :func:`core.maps.load_map`): ``ok`` when a map
  comes back that can be saved (finite numbers, well-formed obstacles and bounds);
  ``format_errors`` when the importer refuses the file with
  :class:`~core.maps.MapFormatError` whose every problem says where (``where: what``);
  anything else, including an unusable map, a poor message or a warning, is a crash;
- codecs ``arcos_random``, ``arcos_garbage``, ``hub_random``, ``hub_garbage``: a stream of
  junk (random bytes, or garbage built from the protocol: corrupted, truncated and fake
  frames or lines) followed by one good packet, fed in random chunks and flushed. ``ok``
  when the decoder rejected nothing, ``format_errors`` when it counted rejected frames or
  lines, ``resynced`` when the good packet after the junk came out (it always should); an
  exception from ``feed`` or ``flush`` is a crash.

The result is a dict ``{"inputs_per_target", "seed", "elapsed_s", "targets": {name:
{"inputs", "crashes", "format_errors", "ok", "resynced", "elapsed_s", "crash_examples"}}}``
(``resynced`` is ``None`` for the importers). Exit status 1 when any target crashed or a
codec failed to resynchronise. Warnings count as crashes (as under the test suite).
"""

from __future__ import annotations

import argparse
import itertools
import json
import random
import shutil
import sys
import tempfile
import time
import traceback
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from core.bench.fuzz_inputs import IMPORTERS, FileCase, importer_case, mutate_bytes
from core.drivers.arcos import (
    CommandDecoder,
    EncoderPacket,
    Packet,
    PacketDecoder,
    SonarReading,
    StandardSIP,
    SyncReply,
    UnknownPacket,
    encode_packet,
)
from core.drivers.hub import (
    HubMessage,
    HubStatus,
    ImuSample,
    LineDecoder,
    RssiSample,
    encode_message,
)
from core.maps import MapFormatError, dumps_map, load_map, validate_map
from core.maps.model import Map

__all__ = ["CODECS", "TARGETS", "TargetCounts", "fuzz_bench", "main"]

CODECS = ("arcos_random", "arcos_garbage", "hub_random", "hub_garbage")
TARGETS = (*IMPORTERS, *CODECS)
_MAX_EXAMPLES = 5


@dataclass
class TargetCounts:
    inputs: int = 0
    crashes: int = 0
    format_errors: int = 0
    ok: int = 0
    resynced: int | None = None
    elapsed_s: float = 0.0
    crash_examples: list[str] = field(default_factory=list)

    def crash(self, index: int, kind: str, what: str) -> None:
        self.crashes += 1
        if len(self.crash_examples) < _MAX_EXAMPLES:
            self.crash_examples.append(f"input {index} ({kind}): {what}")

    def as_dict(self) -> dict[str, Any]:
        return {
            "inputs": self.inputs,
            "crashes": self.crashes,
            "format_errors": self.format_errors,
            "ok": self.ok,
            "resynced": self.resynced,
            "elapsed_s": round(self.elapsed_s, 2),
            "crash_examples": self.crash_examples,
        }


# ----------------------------------------------------------------------------- importers


def map_problems(m: Map) -> list[str]:
    """Why an imported map could not be used (empty when it can): it must serialise and its
    bounds and obstacles must be well-formed (places may still need the user's attention)."""
    out = []
    try:
        dumps_map(m)
    except (ValueError, TypeError) as exc:
        out.append(f"cannot be saved: {exc}")
    out += [p for p in validate_map(m) if p.startswith(("bounds", "obstacles["))]
    return out


def badly_worded(exc: MapFormatError) -> str | None:
    """Why the error's message is not a usable one (``None`` when it is): every problem
    must be a sentence ``where: what`` of bounded length."""
    for problem in exc.problems:
        where, sep, what = problem.partition(":")
        if not sep or not where.strip() or not what.strip():
            return f"problem {problem[:120]!r} does not say where"
        if len(problem) > 600:
            return f"problem of {len(problem)} characters: {problem[:120]!r}..."
    return None if exc.problems else "no problem given"


def check_import(case: FileCase, folder: Path) -> tuple[str, str]:
    """Write ``case`` into the empty ``folder``, import it; ``(outcome, detail)`` with the
    outcome ``ok``, ``format_error`` or ``crash``."""
    for name, data in case.files.items():
        (folder / name).write_bytes(data)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            m = load_map(folder / case.entry, **case.options)
            problems = map_problems(m)
    except MapFormatError as exc:
        wording = badly_worded(exc)
        return (
            ("crash", f"MapFormatError worded badly: {wording}")
            if wording
            else (
                "format_error",
                str(exc),
            )
        )
    except Exception as exc:
        frame = traceback.extract_tb(exc.__traceback__)[-1]
        where = f"{Path(frame.filename).name}:{frame.lineno}"
        return "crash", f"{type(exc).__name__} at {where}: {str(exc)[:200]}"
    if problems:
        return "crash", f"imported an unusable map: {problems[0][:200]}"
    return "ok", ""


def run_importer(target: str, inputs: int, seed: int) -> TargetCounts:
    rng = random.Random(f"{target}:{seed}")
    counts = TargetCounts()
    scratch = Path(tempfile.mkdtemp(prefix=f"nfnav-fuzz-{target}-"))
    try:
        for index in range(inputs):
            case = importer_case(target, rng)
            folder = scratch / "case"
            folder.mkdir()
            outcome, detail = check_import(case, folder)
            shutil.rmtree(folder)
            counts.inputs += 1
            if outcome == "ok":
                counts.ok += 1
            elif outcome == "format_error":
                counts.format_errors += 1
            else:
                counts.crash(index, case.kind, detail)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return counts


# ----------------------------------------------------------------------------- codecs


def random_packet(rng: random.Random) -> Packet:
    """A valid server packet with random field values."""
    roll = rng.randrange(4)
    if roll == 0:
        sonar = tuple(
            SonarReading(rng.randrange(16), rng.randrange(5000)) for _ in range(rng.randrange(8))
        )
        return StandardSIP(
            rng.randrange(65536), rng.randrange(65536), rng.randrange(-2048, 2048), 0, 0, 130,
            sonar=sonar, sip_type=rng.choice((0x32, 0x33)),
        )  # fmt: skip
    if roll == 1:
        return EncoderPacket(rng.randrange(-(2**31), 2**31), rng.randrange(-(2**31), 2**31))
    if roll == 2:
        return SyncReply(rng.randrange(2))
    typed = {0x00, 0x01, 0x02, 0x20, 0x30, 0x31, 0x32, 0x33, 0x34, 0x90, 0xF0, 0xFE, 0xFF}
    kind = rng.choice([t for t in range(256) if t not in typed])
    return UnknownPacket(kind, rng.randbytes(rng.randrange(60)))


def arcos_garbage(rng: random.Random) -> bytes:
    """Junk made of ARCOS pieces: corrupted, truncated and fake frames, lone headers."""
    out = bytearray()
    for _ in range(rng.randint(1, 6)):
        frame = encode_packet(random_packet(rng))
        roll = rng.randrange(6)
        if roll == 0:  # corrupted after the header: fails its checksum (or its count)
            bad = bytearray(frame)
            i = rng.randrange(2, len(bad))
            bad[i] ^= rng.randrange(1, 256)
            out += bad
        elif roll == 1:  # truncated
            out += frame[: rng.randrange(1, len(frame))]
        elif roll == 2:  # a header with an impossible or swallowing count
            out += b"\xfa\xfb" + bytes([rng.choice((0, 1, 2, 3, 200, 255))])
        elif roll == 3:
            out += b"\xfa" * rng.randint(1, 3)
        elif roll == 4:
            out += mutate_bytes(rng, frame)
        else:
            out += rng.randbytes(rng.randrange(40))
    return bytes(out)


def hub_message(rng: random.Random) -> HubMessage:
    roll = rng.randrange(3)
    if roll == 0:

        def vec() -> tuple[float, float, float]:
            return (
                round(rng.uniform(-20, 20), 3),
                round(rng.uniform(-20, 20), 3),
                round(rng.uniform(-20, 20), 3),
            )

        return ImuSample(rng.randrange(2**32), vec(), vec(), vec())
    if roll == 1:
        return RssiSample(rng.randrange(2**32), f"ap{rng.randrange(100)}", -rng.randrange(90))
    return HubStatus(rng.randrange(2**32), rng.random() < 0.5, 50.0, 2.0, rng.randrange(100))


def hub_garbage(rng: random.Random) -> bytes:
    """Junk made of hub lines: bad checksums, cut lines, stray ``$``/``*``, long lines."""
    out = bytearray()
    for _ in range(rng.randint(1, 6)):
        line = encode_message(hub_message(rng))
        roll = rng.randrange(7)
        if roll == 0:  # wrong checksum
            star = line.rindex(b"*")
            out += line[: star + 1] + b"%02X\n" % ((int(line[star + 1 : star + 3], 16) + 1) % 256)
        elif roll == 1:  # cut before its line break
            out += line[: rng.randrange(1, len(line))]
        elif roll == 2:
            out += rng.choice((b"$", b"*", b"$*", b"\r", b"\n", b"$IMU,1,2*00\n", b"$ZZZ*00\n"))
        elif roll == 3:  # an overlong line
            out += b"$" + b"A" * rng.randrange(150, 400) + rng.choice((b"\n", b""))
        elif roll == 4:
            out += mutate_bytes(rng, line)
        elif roll == 5:  # a good line of a type from a later version (skipped)
            body = b"NEW,1,2"
            checksum = 0
            for byte in body:
                checksum ^= byte
            out += b"$" + body + b"*%02X\n" % checksum
        else:
            out += rng.randbytes(rng.randrange(60))
    return bytes(out)


def _chunks(rng: random.Random, data: bytes) -> list[bytes]:
    cuts = sorted(rng.randrange(len(data) + 1) for _ in range(rng.randrange(6)))
    edges = [0, *cuts, len(data)]
    return [data[a:b] for a, b in itertools.pairwise(edges)]


def _arcos_stream(rng: random.Random, junk: bytes, counts: TargetCounts, index: int) -> None:
    good = random_packet(rng)
    stream = junk + encode_packet(good)
    decoder, commands = PacketDecoder(), CommandDecoder()
    out: list[Packet] = []
    try:
        for chunk in _chunks(rng, stream):
            out += decoder.feed(chunk)
            commands.feed(chunk)
        out += decoder.flush()
        commands.flush()
    except Exception as exc:
        counts.crash(index, "stream", f"{type(exc).__name__}: {exc}")
        return
    stats = decoder.stats
    rejected = stats.bad_checksum + stats.bad_count + stats.truncated + stats.malformed
    if rejected:
        counts.format_errors += 1
    else:
        counts.ok += 1
    if out and out[-1] == good:
        assert counts.resynced is not None
        counts.resynced += 1
    elif len(counts.crash_examples) < _MAX_EXAMPLES:
        counts.crash_examples.append(f"input {index}: lost the good packet after {junk.hex()}")


def _hub_stream(rng: random.Random, junk: bytes, counts: TargetCounts, index: int) -> None:
    good = hub_message(rng)
    stream = junk + encode_message(good)
    decoder = LineDecoder()
    out: list[HubMessage] = []
    try:
        for chunk in _chunks(rng, stream):
            out += decoder.feed(chunk)
    except Exception as exc:
        counts.crash(index, "stream", f"{type(exc).__name__}: {exc}")
        return
    stats = decoder.stats
    if stats.bad_checksum + stats.bad_framing + stats.malformed:
        counts.format_errors += 1
    else:
        counts.ok += 1
    if out and out[-1] == good:
        assert counts.resynced is not None
        counts.resynced += 1
    elif len(counts.crash_examples) < _MAX_EXAMPLES:
        counts.crash_examples.append(f"input {index}: lost the good line after {junk!r}")


def run_codec(target: str, inputs: int, seed: int) -> TargetCounts:
    rng = random.Random(f"{target}:{seed}")
    counts = TargetCounts(resynced=0)
    stream: Callable[[random.Random, bytes, TargetCounts, int], None]
    stream = _arcos_stream if target.startswith("arcos") else _hub_stream
    for index in range(inputs):
        if target.endswith("random"):
            junk = rng.randbytes(rng.randrange(600))
        else:
            junk = arcos_garbage(rng) if target.startswith("arcos") else hub_garbage(rng)
        counts.inputs += 1
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            stream(rng, junk, counts, index)
    return counts


# ----------------------------------------------------------------------------- entry points


def fuzz_bench(
    inputs: int = 10_000, seed: int = 0, targets: Sequence[str] = TARGETS
) -> dict[str, Any]:
    """Run ``inputs`` seeded inputs through each target; see the module docstring."""
    unknown = [t for t in targets if t not in TARGETS]
    if unknown:
        raise ValueError(f"unknown targets {unknown}; choose from {', '.join(TARGETS)}")
    if inputs < 1:
        raise ValueError(f"inputs must be at least 1, got {inputs}")
    started = time.perf_counter()
    results: dict[str, Any] = {}
    for target in targets:
        t0 = time.perf_counter()
        run = run_importer if target in IMPORTERS else run_codec
        counts = run(target, inputs, seed)
        counts.elapsed_s = time.perf_counter() - t0
        results[target] = counts.as_dict()
    return {
        "inputs_per_target": inputs,
        "seed": seed,
        "elapsed_s": round(time.perf_counter() - started, 2),
        "targets": results,
    }


def _failed(result: dict[str, Any]) -> bool:
    for counts in result["targets"].values():
        if counts["crashes"] or (
            counts["resynced"] is not None and counts["resynced"] != counts["inputs"]
        ):
            return True
    return False


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m core.bench.fuzz_bench",
        description="Seeded hostile inputs through the map importers and the device codecs.",
    )
    parser.add_argument("--inputs", type=int, default=10_000, help="inputs per target")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--targets", default=",".join(TARGETS), help=f"comma-separated: {', '.join(TARGETS)}"
    )
    parser.add_argument("--json", action="store_true", help="print exactly one JSON object")
    args = parser.parse_args(argv)
    targets = [t.strip() for t in args.targets.split(",") if t.strip()]
    try:
        result = fuzz_bench(args.inputs, args.seed, targets)
    except ValueError as exc:
        print(f"fuzz_bench: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result))
    else:
        header = f"{'target':<14}{'inputs':>8}{'crashes':>9}{'format_err':>11}{'ok':>7}"
        print(header + f"{'resynced':>10}{'time_s':>8}")
        for name, c in result["targets"].items():
            resynced = "-" if c["resynced"] is None else str(c["resynced"])
            print(
                f"{name:<14}{c['inputs']:>8}{c['crashes']:>9}{c['format_errors']:>11}"
                f"{c['ok']:>7}{resynced:>10}{c['elapsed_s']:>8.1f}"
            )
            for example in c["crash_examples"]:
                print(f"    {example}")
        print(f"total {result['elapsed_s']:.1f} s, seed {result['seed']}")
    return 1 if _failed(result) else 0


if __name__ == "__main__":
    sys.exit(main())
