# mcexp: every target sets itself up on a fresh machine (Python >= 3.11 on PATH).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python

.PHONY: install lock test test-fast coverage lint run repro study book book-results lab clean

# uv installs the locked packages (pip's resolver and serial downloads took about 5 times as
# long on a fresh clone); it comes from PyPI into the venv, like every other tool here.
UV := $(VENV)/bin/uv
$(PY):
	$(PYTHON) -m venv $(VENV)
$(UV): | $(PY)
	$(PY) -m pip install --quiet 'uv>=0.9,<1'

# Every package at the version pinned in the lock (the versions the recorded results were made
# with); reinstall whenever the package metadata or the lock changes.  The default install is
# the paper's pipeline, its tests and the book; `RL=1` (make install RL=1, make test RL=1) adds
# the reinforcement-learning baseline's extra, stable-baselines3 with PyTorch (about 5 GB with
# its CUDA libraries), which `make repro` always installs because its baselines stage trains PPO
# (and the drake extra, for its Drake stage).
# Bytecode: every job process, notebook kernel and test subprocess imports SciPy, pandas and
# Matplotlib, and where Python may not write its bytecode caches (PYTHONDONTWRITEBYTECODE, as
# on the team's VMs) each compiled them again, about 4 s a process: 130 of the test suite's
# 670 core-seconds. So this Makefile's commands let Python write them (unexport below): the
# first process to import a module compiles it once, into .venv or beside the sources
# (__pycache__, ignored by git and by DVC's hashes, .dvcignore). Compiling every installed
# package at install instead (uv's --compile-bytecode) took 21.0 s of the default install's
# 24.5 s on the 2-core VM, against 3.5 s without, mostly for modules no command imports.
unexport PYTHONDONTWRITEBYTECODE
LOCK := requirements.lock
BASE_STAMP := $(VENV)/.installed
RL_STAMP := $(VENV)/.installed-rl
DRAKE_STAMP := $(VENV)/.installed-drake
STAMP := $(if $(RL),$(RL_STAMP),$(BASE_STAMP)) $(if $(DRAKE),$(DRAKE_STAMP))
$(BASE_STAMP): pyproject.toml $(LOCK) | $(UV)
	$(UV) pip install --quiet --python $(PY) -c $(LOCK) -e '.[dev,pipeline,book]'
	touch $(BASE_STAMP)
$(RL_STAMP): pyproject.toml $(LOCK) | $(UV)
	$(UV) pip install --quiet --python $(PY) -c $(LOCK) -e '.[dev,pipeline,book,rl]'
	touch $(RL_STAMP) $(BASE_STAMP)
# `DRAKE=1` adds the drake extra (pydrake, about 210 MB): the planar scenes in Drake.
$(DRAKE_STAMP): pyproject.toml $(LOCK) | $(BASE_STAMP)
	$(UV) pip install --quiet --python $(PY) -c $(LOCK) -e '.[drake]'
	touch $(DRAKE_STAMP)

# Refresh the lock from pyproject.toml's ranges (Linux x86_64, this Python), keeping every pin
# that still fits them; `make lock UPGRADE=1` moves each package to its newest allowed version.
lock: | $(UV)
	$(UV) pip compile pyproject.toml --extra dev --extra pipeline --extra book \
	  --extra rl --extra notebook --extra drake --python $(PY) --annotation-style line --custom-compile-command 'make lock' \
	  $(if $(UPGRADE),--upgrade) --quiet -o $(LOCK)

# MathJax from the npm registry, served from the book's own static files (no CDN).
MATHJAX := book/_static/mathjax/tex-chtml.js
$(MATHJAX):
	mkdir -p book/_static/mathjax
	tmp=$$(mktemp -d) && cd $$tmp && npm pack --silent mathjax@3.2.2 >/dev/null && \
	  tar xzf mathjax-3.2.2.tgz && cp -r package/es5/. $(CURDIR)/book/_static/mathjax/

install: $(STAMP)

# JupyterLab with the notebook extra; the MyST notebooks open as notebooks (Jupytext), reading
# results/ (or MCEXP_RESULTS).
LAB_STAMP := $(VENV)/.lab
LAB_SETTINGS := $(VENV)/share/jupyter/lab/settings/overrides.json
$(LAB_STAMP): pyproject.toml $(LOCK) notebooks/lab-settings.json | $(STAMP)
	$(UV) pip install --quiet --python $(PY) -c $(LOCK) -e '.[dev,pipeline,book,notebook]'
	mkdir -p $(dir $(LAB_SETTINGS)) && cp notebooks/lab-settings.json $(LAB_SETTINGS)
	touch $(LAB_STAMP)

lab: $(LAB_STAMP)
	MCEXP_RESULTS="$${MCEXP_RESULTS:-$(CURDIR)/results}" $(VENV)/bin/jupyter lab notebooks \
	  $$([ "$$(id -u)" = 0 ] && echo --allow-root) $(LAB_ARGS)

test: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .
	$(VENV)/bin/lint-imports
	$(PY) -m pytest -n auto

# The fast, in-process tier alone (no subprocess sweeps, no book).
test-fast: $(STAMP)
	$(PY) -m pytest -n auto -m "not slow"

# The suite (as make test runs it) under coverage, subprocesses included (pyproject.toml).
coverage: $(STAMP)
	$(PY) -m coverage erase
	$(PY) -m coverage run -m pytest -n auto
	$(PY) -m coverage combine -q
	$(PY) -m coverage report

lint: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .
	$(VENV)/bin/lint-imports

run: $(STAMP)
	$(PY) -m mcexp +task=mmpih -m

# The whole paper: every experiment sweep, the sensitivity study, the success maps, the Drake
# check, the report and the book (dvc.yaml), each stage run where it changed. PPO's trainings
# (about 26 h of the 2-core VM, against about 90 min for every other stage) are held unless
# RL=1: the stages that read them (the baselines table, the curves, PPO's exploration) run on
# their recorded results, so the RL extra is installed either way (mcexp repro --help).
# FORCE=1 runs every stage, changed or not: the pipeline's length from nothing.
# `study` adds the four studies outside the book's pipeline: the training options, twice the
# default budget, the samples per update and the start policy, and the uncalibrated scene's
# pih 0.385 row trained as before the samples study (R = 15 in 24 updates).
repro: $(RL_STAMP) $(DRAKE_STAMP) $(MATHJAX)
	PATH="$(CURDIR)/$(VENV)/bin:$$PATH" DVC_NO_ANALYTICS=1 $(VENV)/bin/mcexp repro $(if $(RL),--rl) $(if $(FORCE),--force)

study: $(STAMP)
	PATH="$(CURDIR)/$(VENV)/bin:$$PATH" DVC_NO_ANALYTICS=1 $(VENV)/bin/dvc repro training budget samples start pih_uncalibrated_r15

# The report as a Jupyter Book, from results/ or RESULTS=<a folder of sweeps named like the
# stages, e.g. multirun after python -m mcexp +task=pih -m>; each page says which sweep it
# shows, and runs a small stand-in (saying so) for a sweep that is absent. --all: Sphinx
# otherwise rebuilds only the pages whose source changed, and a notebook whose results (or
# RESULTS) changed would keep the pages of its last build.
RESULTS ?= $(if $(MCEXP_RESULTS),$(MCEXP_RESULTS),results)
book-results:
ifeq ($(origin RESULTS),command line)
	@test -d "$(RESULTS)" || { echo "make book: error: RESULTS=$(RESULTS): no such folder" >&2; exit 2; }
endif

book: book-results $(STAMP) $(MATHJAX)
	MCEXP_RESULTS="$(abspath $(RESULTS))" $(VENV)/bin/jupyter-book build book \
	  --all --warningiserror --keep-going

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis book/_build .coverage .coverage.*
