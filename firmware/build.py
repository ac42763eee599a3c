"""Build the sensor-hub sketch for an Arduino Uno with Debian's AVR toolchain.

    python firmware/build.py [--out DIR]

Needs the Debian packages ``gcc-avr``, ``avr-libc`` and ``arduino-core-avr`` (the Arduino
core and its Wire / SoftwareSerial libraries under /usr/share/arduino). Compiles the core,
the two libraries and the sketch with ``-Os`` for the ATmega328P at 16 MHz, links
``nfhub.elf`` and writes ``nfhub.hex`` (flash it with ``avrdude -p m328p -c arduino
-P /dev/ttyACM0 -b 115200 -U flash:w:nfhub.hex``). Prints the program and data sizes;
exits 1 if they do not fit the chip, 2 if the toolchain is missing.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ARDUINO = Path("/usr/share/arduino/hardware/arduino/avr")
SKETCH = Path(__file__).resolve().parent / "nfhub" / "nfhub.ino"
FLASH_BYTES = 32256  # 32 KiB minus the Uno's boot loader
RAM_BYTES = 2048
MCU = ["-mmcu=atmega328p", "-DF_CPU=16000000L", "-DARDUINO=10807", "-DARDUINO_AVR_UNO"]
MCU += ["-DARDUINO_ARCH_AVR"]
COMMON = ["-Os", "-ffunction-sections", "-fdata-sections", "-flto"]


def toolchain_missing() -> str | None:
    """Why the sketch cannot be built here, or ``None`` if it can."""
    for tool in ("avr-gcc", "avr-g++", "avr-objcopy", "avr-size"):
        if shutil.which(tool) is None:
            return f"{tool} not found (Debian: apt-get install gcc-avr avr-libc)"
    if not (ARDUINO / "cores" / "arduino" / "Arduino.h").is_file():
        return f"Arduino core not found in {ARDUINO} (Debian: apt-get install arduino-core-avr)"
    return None


def _sources() -> list[Path]:
    core = ARDUINO / "cores" / "arduino"
    files = sorted(p for p in core.iterdir() if p.suffix in (".c", ".cpp", ".S"))
    for lib in ("Wire", "SoftwareSerial"):
        files += sorted(
            p
            for p in (ARDUINO / "libraries" / lib / "src").rglob("*")
            if p.suffix in (".c", ".cpp")
        )
    return files


def build(out: Path) -> tuple[int, int]:
    """Build into ``out``; returns (program bytes, static data bytes)."""
    includes = [f"-I{ARDUINO / 'cores' / 'arduino'}", f"-I{ARDUINO / 'variants' / 'standard'}"]
    for lib in ("Wire", "SoftwareSerial"):
        src = ARDUINO / "libraries" / lib / "src"
        includes += [f"-I{src}", f"-I{src / 'utility'}"]
    objects: list[Path] = []
    for i, source in enumerate([*_sources(), SKETCH]):
        obj = out / f"{i:02d}_{source.stem}.o"
        # Warnings are errors in the sketch; the vendor's core and libraries are not ours.
        warnings = ["-Wall", "-Wextra", "-Werror"] if source == SKETCH else ["-w"]
        if source.suffix == ".c":
            cmd = ["avr-gcc", "-std=gnu11", *COMMON, *MCU, *includes]
        elif source.suffix == ".S":
            cmd = ["avr-gcc", "-x", "assembler-with-cpp", "-flto", *MCU, *includes]
        else:
            cmd = ["avr-g++", "-std=gnu++11", "-fno-exceptions", "-fno-threadsafe-statics"]
            # Debian's core was written for a newer avr-libc, whose float.h has DECIMAL_DIG
            # (17 digits round-trip a double).
            cmd += [*COMMON, *MCU, *includes, "-DDECIMAL_DIG=17"]
            if source == SKETCH:
                cmd += ["-x", "c++"]
        subprocess.run([*cmd, *warnings, "-c", str(source), "-o", str(obj)], check=True)
        objects.append(obj)
    elf = out / "nfhub.elf"
    link = ["avr-gcc", "-Os", "-flto", "-fuse-linker-plugin", "-Wl,--gc-sections", *MCU]
    subprocess.run([*link, *map(str, objects), "-o", str(elf), "-lm"], check=True)
    subprocess.run(
        ["avr-objcopy", "-O", "ihex", "-R", ".eeprom", str(elf), str(out / "nfhub.hex")], check=True
    )
    sizes = subprocess.run(["avr-size", "-A", str(elf)], check=True, capture_output=True, text=True)
    section = {}
    for row in sizes.stdout.splitlines():
        parts = row.split()
        if len(parts) >= 2 and parts[1].isdigit():
            section[parts[0]] = int(parts[1])
    program = section.get(".text", 0) + section.get(".data", 0)
    data = section.get(".data", 0) + section.get(".bss", 0)
    return program, data


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="output folder (default: a temporary one)")
    args = parser.parse_args(argv)
    missing = toolchain_missing()
    if missing:
        print(f"cannot build the hub firmware: {missing}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        program, data = build(out)
    print(f"nfhub: program {program} of {FLASH_BYTES} bytes, data {data} of {RAM_BYTES} bytes")
    return 0 if program <= FLASH_BYTES and data <= RAM_BYTES else 1


if __name__ == "__main__":
    raise SystemExit(main())
