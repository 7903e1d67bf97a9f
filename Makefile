# Quick start: `make demo` (the main job on the embedded benchmark) and `make test`.
# Each target creates or refreshes the virtual environment it needs.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DATA ?= data
PRESET ?= small

.PHONY: install demo test bench lint clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/clpr synth --preset $(PRESET) --out $(DATA)/synth-$(PRESET)
	$(BIN)/clpr prepare synth $(DATA)/synth-$(PRESET) --out $(DATA)/synth-$(PRESET)-prepared --reuse
	$(BIN)/clpr sweep sweeps/demo.yaml --out runs/demo --prepared $(DATA)/synth-$(PRESET)-prepared

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python benchmarks/synth_speed.py
	$(BIN)/python experiments/synth_difficulty.py
	$(BIN)/clpr baseline $(DATA)/synth-$(PRESET)-prepared --descriptor ring_height

lint: $(STAMP)
	$(BIN)/ruff check clpr tests benchmarks experiments examples

clean:
	rm -rf $(VENV) .pytest_cache
