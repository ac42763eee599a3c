# Two entry points: `make run` and `make test`. Both create or refresh the virtual
# environment and install only what is missing (a stamp file tracks pyproject.toml).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
MAP    ?= maps/cluttered.json
PLOT   ?= demo-trajectory.png

.PHONY: run test lint typecheck pytest bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[dev,bench]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/nfnav run --map $(MAP) --robot p3at --plot $(PLOT)
	@echo "trajectory plot written to $(PLOT)"

lint: $(STAMP)
	$(BIN)/ruff check core server tests
	$(BIN)/ruff format --check core server tests

typecheck: $(STAMP)
	$(BIN)/mypy core server

pytest: $(STAMP)
	$(BIN)/python -m pytest -n 2 -q

test: lint typecheck pytest

bench: $(STAMP)
	$(BIN)/nfnav bench --profile
	$(BIN)/nfnav bench --maps maps

clean:
	rm -rf $(VENV) .mypy_cache .ruff_cache .pytest_cache
