# imuchar: build the IMU characterization report.  `make help` lists the targets.
#
# Every build uses the pinned environment in requirements.lock, installed into .venv.
# Real file targets: a second `make report` with nothing changed does no work, and `make -j2` is safe.

RUNS ?= data/runs.toml
OUT ?= reports
PYTHON ?= python3

VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-from-lock
REPLICA_STAMP := data/replica/.generated
# The plug-in (imuchar_helpers/plugins.py) whose replica `make data` writes.
REPLICA_PLUGIN := thesis

export PY
# The manifest's and the report folder's paths reach the build only through the environment (taken verbatim, never
# expanded by make nor parsed by a shell), so any character in them is safe; the build checks them.
export IMUCHAR_RUNS := $(value RUNS)
export IMUCHAR_OUT := $(value OUT)
export IMUCHAR_FILE := $(or $(value FILE),$(value CSV))
export IMUCHAR_RATE := $(value RATE)
export IMUCHAR_MAKE := $(MAKE)
# How many chapters make report runs at once: JOBS=N, else the caller's -jN, else the machine's cores (the build checks it).
# A sub-make (make quick's report) keeps its parent's JOBS through the environment.
export IMUCHAR_JOBS := $(or $(value JOBS),$(value IMUCHAR_JOBS))
# The Dask build (DASK=local, SCHEDULER=tcp://host:8786, DASK_WORKERS=N) and the read-once cache's bounds
# (CACHE_MAX_GB, CACHE_MAX_DAYS) reach the build the same way, verbatim; the build checks them. A sub-make keeps
# its parent's through the environment.
export IMUCHAR_DASK := $(or $(value DASK),$(value IMUCHAR_DASK))
export IMUCHAR_SCHEDULER := $(or $(value SCHEDULER),$(value IMUCHAR_SCHEDULER))
export IMUCHAR_DASK_WORKERS := $(or $(value DASK_WORKERS),$(value IMUCHAR_DASK_WORKERS))
export IMUCHAR_CACHE_MAX_GB := $(or $(value CACHE_MAX_GB),$(value IMUCHAR_CACHE_MAX_GB))
export IMUCHAR_CACHE_MAX_DAYS := $(or $(value CACHE_MAX_DAYS),$(value IMUCHAR_CACHE_MAX_DAYS))
# Make would otherwise export every command-line variable (expanded: RUNS='$(shell ...)' would run) to recipes and sub-makes.
unexport $(foreach v,$(.VARIABLES),$(if $(filter command line,$(origin $(v))),$(v)))
MAKEOVERRIDES :=
# Headless, reproducible figures and no kernel chatter.
export MPLBACKEND := Agg
export PYDEVD_DISABLE_FILE_VALIDATION := 1
export JUPYTER_PLATFORM_DIRS := 1

.DEFAULT_GOAL := help
.PHONY: help setup data report pdf test test-fast lint golden bench validate lab clean clean-all lock new-layout quick quick-report

help: ## list the targets
	@echo "imuchar: IMU characterization notebooks, papermill + nbconvert"
	@echo
	@grep -E '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | sed 's/:.*## /\t/' | awk -F'\t' '{printf "  make %-10s %s\n", $$1, $$2}'
	@echo
	@printf '  variables: RUNS=%s (the run manifest)  OUT=%s (the report folder)\n' "$$IMUCHAR_RUNS" "$$IMUCHAR_OUT"
	@printf '             JOBS=%s (chapters make report runs at once; default: the -j given, else one per core, %s here; JOBS=1: serial)\n' "$${IMUCHAR_JOBS:-(unset)}" "$$(nproc 2>/dev/null || echo 1)"
	@printf '             DASK=local (a local Dask cluster of DASK_WORKERS=2 processes) or SCHEDULER=tcp://host:8786 (a running one); DASK=0: the plain build\n'
	@printf '             CACHE_MAX_GB=20 CACHE_MAX_DAYS=30 (the read-once cache in OUT/.cache is trimmed to these at the start of make report)\n'

setup: $(STAMP) ## create .venv from the pinned lock

$(STAMP): requirements.lock pyproject.toml
	@echo "setting up $(VENV) from requirements.lock ..." >&2
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@$(PY) -m pip install -qq --disable-pip-version-check -r requirements.lock
	@$(PY) -m pip install -qq --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $@

data: $(REPLICA_STAMP) ## generate the SYNTHETIC replica recordings (the published reference's plug-in)

$(REPLICA_STAMP): imuchar_helpers/$(REPLICA_PLUGIN)/replica.py imuchar_helpers/analysis/noise.py imuchar_helpers/$(REPLICA_PLUGIN)/data/published.toml | $(STAMP)
	@echo "generating the SYNTHETIC replica in data/replica ..."
	@$(PY) -m imuchar_helpers.$(REPLICA_PLUGIN).replica data/replica
	@touch $@

# One build per OUT at a time (a lock in OUT/.build); the build stops if this make is killed. See imuchar_helpers/pipeline/build.py.
report: $(STAMP) $(REPLICA_STAMP) ## execute every chapter of every run in RUNS (one per core at once; JOBS=N) and write OUT/index.html
	+@IMUCHAR_PARENT_PID=$$PPID "$$PY" -m imuchar_helpers.pipeline report

pdf: report ## the whole companion (front page and every chapter) as OUT/report.pdf, printed by headless chromium
	@command -v chromium >/dev/null || command -v chromium-browser >/dev/null || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then echo "installing Debian's chromium for make pdf ..."; \
	    apt-get update -qq && apt-get install -y -qq chromium >/dev/null; \
	  else echo "make pdf needs Debian's chromium: sudo apt-get install chromium"; exit 2; fi; }
	@"$$PY" -m imuchar_helpers.pipeline pdf

test: $(STAMP) $(REPLICA_STAMP) ## the whole test suite: all but notebook execution on 2 processes, then the notebook tests (each a build of its own on the cores) one at a time
	@$(PY) -m pytest -q -n 2 -m "not notebook" --durations=10
	@$(PY) -m pytest -q -m notebook --durations=15

test-fast: $(STAMP) ## the tests without notebook execution, make subprocesses or long runs (slow), on 2 processes: under a minute
	@$(PY) -m pytest -q -n 2 -m "not notebook and not slow"

lint: $(STAMP) ## check the code with ruff (pyflakes, pycodestyle, isort, pydocstyle, complexity; pyproject.toml)
	@$(VENV)/bin/ruff check .

golden: report ## refresh the replica static run's golden metrics snapshot (tests/golden/) from OUT, after a change you meant
	@"$$PY" tests/golden.py update "$$IMUCHAR_OUT/replica-static/metrics.json"

bench: $(STAMP) ## benchmarks (speed ratios measured in one run)
	@$(PY) bench/bench_allan.py
	@$(PY) bench/bench_windowed.py
	@$(PY) bench/bench_noise_model.py
	@$(PY) bench/bench_imports.py

validate: $(STAMP) ## Monte Carlo of the noise model (bias, spread, coverage, Whittle bound), then known records through the build
	@status=0; $(PY) bench/validate_noise_model.py || status=1; $(PY) bench/validate_real_parts.py || status=1; $(PY) bench/validate_report.py || status=1; exit $$status

lab: $(STAMP) $(REPLICA_STAMP) ## open the notebooks in JupyterLab
	@$(VENV)/bin/jupyter lab --notebook-dir=. notebooks/

# FILE (or CSV) and RATE reach the commands through the environment (IMUCHAR_FILE, IMUCHAR_RATE), never pasted into a command line.
new-layout: $(STAMP) ## print a layout guessed from a recording (CSV, Parquet, LVM, ULog, ROS bag): make new-layout FILE=path [RATE=Hz]
	@test -n "$$IMUCHAR_FILE" || { echo "usage: make new-layout FILE=path/to/recording [RATE=Hz] > data/layouts/mine.toml"; exit 2; }
	@"$$PY" -m imuchar_helpers.io.layout_guess $${IMUCHAR_RATE:+--rate "$$IMUCHAR_RATE"} -- "$$IMUCHAR_FILE"

QUICK := reports/quick
quick: $(STAMP) ## guess a recording's layout and build its static chapters in reports/quick: make quick FILE=path [RATE=Hz]
	@test -n "$$IMUCHAR_FILE" || { echo "usage: make quick FILE=path/to/recording [RATE=Hz]   (RATE for a table without a time column)"; exit 2; }
	@"$$PY" -m imuchar_helpers.chapters.quick --out "$(QUICK)" --rate "$$IMUCHAR_RATE" -- "$$IMUCHAR_FILE"
	@$(MAKE) --no-print-directory quick-report RUNS="$(QUICK)/runs.toml" OUT="$(QUICK)"

# make report without the SYNTHETIC replica: a user's recording does not need it (make quick's build).
quick-report: $(STAMP)
	+@IMUCHAR_PARENT_PID=$$PPID "$$PY" -m imuchar_helpers.pipeline report

lock: ## re-pin requirements.lock from pyproject.toml (needs the package registry)
	@rm -rf .lock-venv && $(PYTHON) -m venv .lock-venv
	@.lock-venv/bin/pip install --quiet --upgrade pip setuptools wheel
	@.lock-venv/bin/pip install --quiet -e '.[test]'
	@{ echo "# Pinned environment for imuchar (Python 3.11). Generated by 'make lock'; do not edit by hand."; \
	   echo "# environment.yml must agree with these pins (tests/pipeline/test_environment.py checks it)."; \
	   .lock-venv/bin/pip freeze --all --exclude-editable | grep -v '^pip==' | sort -f; } > requirements.lock
	@rm -rf .lock-venv
	@echo "requirements.lock updated; update environment.yml to match"

clean: ## remove the report folder OUT, only if a build made it (keeps .venv and the generated data)
	@$(if $(wildcard $(PY)),$(PY),$(PYTHON)) -m imuchar_helpers.io.out_folder clean

clean-all: clean ## also remove the generated data and .venv
	rm -rf data/replica $(VENV)
