# Two commands do all the set-up on a fresh machine:
#   make demo   create .venv, run the default suite on the shipped data, rebuild and print the leaderboards
#   make test   create .venv if missing, run the tests
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
BENCH := $(VENV)/bin/bench
STAMP := $(VENV)/.installed
TORCH_VERSION := 2.13.0
# FORCE=1 re-runs cells that the store already holds.
FORCE ?=
FORCE_FLAG := $(if $(FORCE),--force,)

.PHONY: demo test bench regress leaderboard clean venv

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	# torch first, from the CPU build: a bare "torch" requirement would pull a CUDA build of several GB.
	$(PY) -m pip install -q torch==$(TORCH_VERSION)
	$(PY) -m pip install -q -e '.[dev]'
	# trackeval declares opencv-python (clashes with headless) and a newer numpy pin: take it without deps.
	$(PY) -m pip install -q tabulate && $(PY) -m pip install -q --no-deps trackeval==1.3.0
	touch $(STAMP)

demo: $(STAMP)
	$(BENCH) suite default $(FORCE_FLAG)
	$(BENCH) leaderboard
	$(BENCH) leaderboard --print

test: $(STAMP)
	$(PY) -m pytest

bench: $(STAMP)
	$(PY) -m pytest benchmarks --benchmark-only -p no:cacheprovider

regress: $(STAMP)
	$(BENCH) regress

leaderboard: $(STAMP)
	$(BENCH) leaderboard

clean:
	rm -rf $(VENV) .pytest_cache .benchmarks build *.egg-info
