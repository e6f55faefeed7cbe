# Two commands do all the set-up on a fresh machine:
#   make demo   create .venv, run the default suite on the shipped data into a scratch store, print its tables
#               and whether each cell reproduced the committed record (the committed store is not touched)
#   make test   create .venv if missing, run the tests
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
BENCH := $(VENV)/bin/bench
STAMP := $(VENV)/.installed
TORCH_VERSION := 2.13.0

# LeRobot 0.4.4 imports torchvision, which only works here as the torch 2.14.1 + torchvision 0.29.1 pair
# (a 5.9 GB CUDA build that runs on the CPU): it gets its own environment, .venv-lerobot.
LR_VENV := .venv-lerobot
LR_STAMP := $(LR_VENV)/.installed

.PHONY: demo test test-slow bench regress leaderboard clean venv lerobot lerobot-test

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	# torch first, from the CPU build: a bare "torch" requirement would pull a CUDA build of several GB.
	$(PY) -m pip install -q torch==$(TORCH_VERSION)
	# compat: the package's folder on sys.path through a plain .pth (the default's import hook costs every
	# interpreter start about 13 ms)
	$(PY) -m pip install -q -e '.[dev]' --config-settings editable_mode=compat
	# trackeval declares opencv-python (clashes with headless) and a newer numpy pin: take it without deps.
	$(PY) -m pip install -q tabulate && $(PY) -m pip install -q --no-deps trackeval==1.3.0
	# mediapipe declares opencv-contrib-python, which would overwrite opencv-python-headless's cv2/: keep one OpenCV
	$(PY) -m pip install -q --no-deps mediapipe==1.2.3 && $(PY) -m pip install -q 'absl-py~=2.3' certifi 'flatbuffers~=25.9'
	touch $(STAMP)

lerobot: $(LR_STAMP)

$(LR_STAMP): pyproject.toml
	$(PYTHON) -m venv $(LR_VENV)
	$(LR_VENV)/bin/python -m pip install -q torch==2.14.1 torchvision==0.29.1
	$(LR_VENV)/bin/python -m pip install -q --no-deps lerobot==0.4.4
	$(LR_VENV)/bin/python -m pip install -q 'datasets>=4,<5' 'huggingface-hub>=0.34.2,<0.36' 'av>=15,<16' \
		'accelerate>=1.10,<2' 'packaging<26' pyarrow pillow pytest
	$(LR_VENV)/bin/python -m pip install -q -e .
	touch $(LR_STAMP)

lerobot-test: $(LR_STAMP)
	HF_HUB_OFFLINE=1 $(LR_VENV)/bin/python -m pytest tests/io/test_lerobot.py -p no:cacheprovider

demo: $(STAMP)
	@scratch="$$(mktemp -d)"; trap 'rm -rf "$$scratch"' EXIT; \
	$(BENCH) suite default --store "$$scratch/store" && \
	$(BENCH) leaderboard --store "$$scratch/store" --out "$$scratch/leaderboards" --print && \
	$(BENCH) compare leaderboards/results "$$scratch/store" --check

# byte-compiled first, as an installed package is: where PYTHONDONTWRITEBYTECODE is set, every interpreter the
# tests and benchmarks start would otherwise compile the package again
COMPILE := $(PY) -m compileall -q bench tests benchmarks >/dev/null

test: $(STAMP)
	$(COMPILE)
	OPENBLAS_NUM_THREADS=1 $(PY) -m pytest

test-slow: $(STAMP)
	$(COMPILE)
	OPENBLAS_NUM_THREADS=1 $(PY) -m pytest -m slow

# the benchmarks, one run, one process per file (no file's threads or heap slow the next): figures and provenance
# to leaderboards/performance.json, then the README's Performance section regenerated from that file (a benchmark
# below its floor fails the run, and the committed figures are left as they were)
bench: $(STAMP)
	@$(COMPILE)
	@parts="$$(mktemp -d)"; trap 'rm -rf "$$parts"' EXIT; \
	for f in benchmarks/test_*.py; do \
		OPENBLAS_NUM_THREADS=1 $(PY) -m pytest "$$f" --benchmark-only -p no:cacheprovider -s \
			--perf-json "$$parts/$$(basename "$$f" .py).json" || exit 1; \
	done; \
	$(PY) -m bench.report.performance --merge "$$parts"/*.json

regress: $(STAMP)
	$(BENCH) regress

leaderboard: $(STAMP)
	$(BENCH) leaderboard

clean:
	rm -rf $(VENV) $(LR_VENV) .pytest_cache .benchmarks build *.egg-info
