# Two entry points: `make run` and `make test`. Both create or refresh the virtual
# environment and install only what is missing (a stamp file tracks pyproject.toml).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
MAP    ?= maps/cluttered.json
PLOT   ?= demo-trajectory.png
SPEED  ?= 1
CHROMIUM ?= /usr/bin/chromium
SUDO   := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
WEB_DEPS := web/node_modules/.package-lock.json

.PHONY: run demo test lint typecheck pytest bench clean web web-check browser e2e avr

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[dev,bench]'
	touch $(STAMP)

# The console: simulator backend, the default map; prints the URL and the token.
run: $(STAMP) web
	$(BIN)/nfnav serve --map $(MAP) --speed $(SPEED)

demo: $(STAMP)
	$(BIN)/nfnav run --map $(MAP) --robot p3at --plot $(PLOT)
	@echo "trajectory plot written to $(PLOT)"

# The web client: dependencies from the committed lock file, built into server/web_dist
# (package data, so the wheel carries the console).
$(WEB_DEPS): web/package.json web/package-lock.json
	cd web && npm ci --no-audit --no-fund
	touch $(WEB_DEPS)

web: $(WEB_DEPS)
	cd web && npm run build

web-check: $(WEB_DEPS)
	cd web && npm run typecheck

# Debian's Chromium for the end-to-end suite; a missing browser that cannot be installed
# fails the build (never a skip).
browser:
	@test -x $(CHROMIUM) || ($(SUDO) apt-get update && $(SUDO) apt-get install -y chromium)
	@test -x $(CHROMIUM)

# Debian's AVR toolchain, so the sensor hub's sketch compiles in the test suite (a missing
# toolchain that cannot be installed fails the build, never a skip).
ARDUINO_AVR := /usr/share/arduino/hardware/arduino/avr

avr:
	@(command -v avr-gcc >/dev/null && test -d $(ARDUINO_AVR)) || ($(SUDO) apt-get update && $(SUDO) apt-get install -y gcc-avr avr-libc arduino-core-avr)
	@command -v avr-gcc >/dev/null && test -d $(ARDUINO_AVR)

e2e: $(STAMP) web browser
	cd web && NFNAV_CHROMIUM=$(CHROMIUM) npm run e2e

lint: $(STAMP)
	$(BIN)/ruff check cli client core server tests examples
	$(BIN)/ruff format --check cli client core server tests examples

typecheck: $(STAMP)
	$(BIN)/mypy cli client core server

pytest: $(STAMP) web avr
	$(BIN)/python -m pytest -n 2 -q

test: lint typecheck pytest web-check e2e

bench: $(STAMP)
	$(BIN)/nfnav bench --profile
	$(BIN)/nfnav bench --maps maps

clean:
	rm -rf $(VENV) .mypy_cache .ruff_cache .pytest_cache
