# tbc: every target sets itself up on a fresh machine.
#   make test   - create .venv if missing, install tbc[dev,docs] with pinned constraints, run pytest, build the docs
#   make demo   - same set-up, then Fetch teaches YuMi Pick & Place zero-shot (the recipe at 1/10 scale, minutes)
#   make docs   - Sphinx HTML, warnings are errors
#   make bench  - run the benchmarks (writes benchmarks/results/*.json)
#   make lint   - ruff
SHELL := /bin/bash
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.stamp-install
export MUJOCO_GL ?= osmesa
export PYOPENGL_PLATFORM ?= osmesa
export OMP_NUM_THREADS ?= 1

.PHONY: setup test demo docs bench lint clean sysdeps

setup: $(STAMP)

# Offscreen rendering on CPU needs Debian's libosmesa6 (installed once, skipped when present).
sysdeps:
	@dpkg -s libosmesa6 >/dev/null 2>&1 || { \
	  echo "installing libosmesa6 (offscreen MuJoCo rendering)"; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libosmesa6 >/dev/null) \
	  || { echo "error: could not install libosmesa6; install it (apt-get install libosmesa6) for rendering" >&2; exit 1; }; }

# Re-installs only when pyproject.toml or constraints.txt change.
$(STAMP): pyproject.toml constraints.txt | sysdeps
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -c constraints.txt torch==2.13.0
	$(PY) -m pip install -q --disable-pip-version-check -c constraints.txt -e '.[dev,docs]'
	@touch $(STAMP)

test: setup
	$(PY) -m pytest -q
	$(MAKE) --no-print-directory docs

demo: setup
	$(PY) examples/transfer.py --recipe fetch_to_yumiconstrained/pickandplace --scale 0.1 --until zero_shot \
	  --workers 2 --out runs/demo

docs: setup
	rm -rf docs/_build docs/api/generated
	$(VENV)/bin/sphinx-build -W --keep-going -q -b html docs docs/_build/html

# What the results page (BENCHMARKS.md) shows that takes minutes: step rates, IK, DTW, twins, `make demo`;
# then the page is written anew. The recipes' learning curves take hours: examples/transfer.py per recipe.
bench: setup
	$(PY) benchmarks/env_speed.py
	$(PY) benchmarks/hand_speed.py
	$(PY) benchmarks/yumi_speed.py
	$(PY) benchmarks/ik.py
	$(PY) benchmarks/dtw_realign.py
	$(PY) benchmarks/twins.py --pairs fetch_to_yumiconstrained handtips_to_yumiconstrained --episodes 5000 --workers 2
	$(PY) benchmarks/quick_pipeline.py
	$(PY) benchmarks/report.py

lint: setup
	$(VENV)/bin/ruff check tbc tests examples benchmarks

clean:
	rm -rf $(VENV) docs/_build docs/api/generated runs
