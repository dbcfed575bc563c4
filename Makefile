# The README's two commands: `make repro` (set up, then run the whole pipeline on the embedded
# default) and `make test` (set up, then run the fast test suite). Both share the install step.
VENV   ?= .venv
PYTHON ?= python3
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.anavi-installed

export PREFECT_SERVER_ANALYTICS_ENABLED := false
export DO_NOT_TRACK := 1
export DVC_NO_ANALYTICS := 1
# Prefect: result cache and run history in the project (.prefect/); a run reports to PREFECT_API_URL when
# set (`prefect server start`), else to one temporary server per command (`make repro`: one for the whole
# `dvc repro`, `python -m flows.api`, so that no stage boots its own).  Console logging: anavi/cli/__init__.py.
export PREFECT_HOME := $(CURDIR)/.prefect
export PATH := $(CURDIR)/$(BIN):$(PATH)

.PHONY: install lock browser repro ablations test test-all bench clean-data

install: $(STAMP)

# The environment is the lock file: every package (dependencies of the dependencies included) at the
# version and with the hashes of requirements.lock, nothing resolved at install time; then anavi itself,
# editable, without touching them.  tests/test_environment.py checks that the running versions equal the lock.
$(STAMP): pyproject.toml requirements.lock
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --require-hashes --no-deps -r requirements.lock
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $(STAMP)

# Renew requirements.lock from pyproject.toml (the newest versions its ranges allow, CPython 3.11 on Linux
# x86-64, with the sha256 of every file), with uv in a venv of its own (.venv-lock, not the project's);
# then `make install` installs the new lock.
UV_VERSION := 0.13.15
lock:
	@test -x .venv-lock/bin/uv || { $(PYTHON) -m venv .venv-lock && .venv-lock/bin/python -m pip install --quiet --disable-pip-version-check uv==$(UV_VERSION); }
	.venv-lock/bin/uv pip compile pyproject.toml --extra test --generate-hashes --upgrade \
	  --python-version 3.11 --python-platform x86_64-unknown-linux-gnu \
	  --custom-compile-command "make lock" --quiet -o requirements.lock

# Headless Chromium for the report's screenshot test (Debian's package; skipped where it cannot be installed).
browser:
	@test -x /usr/bin/chromium || command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "anavi: installing Debian chromium (report screenshot test)"; \
	    apt-get install -y -qq --no-install-recommends chromium >/dev/null 2>&1 || \
	    { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq --no-install-recommends chromium >/dev/null 2>&1; } || \
	    echo "anavi: could not install chromium; the report screenshot test will be skipped"; \
	  else echo "anavi: no chromium and no root apt-get; the report screenshot test will be skipped"; fi; }

repro: install
	@test -d .dvc || $(BIN)/dvc init --quiet
	@$(BIN)/dvc config core.analytics false
	$(BIN)/python -m flows.api $(BIN)/dvc repro
	@echo "anavi: pipeline outputs are in data/ (plans: data/scenes/floor_plans.png, poses: data/poses/previews.png, labels: data/labels/histogram.png, views: data/views/contact_sheet.png, maps: data/maps/maps.png, plan: data/plan/pareto.png)"
	@echo "anavi: the report is $(CURDIR)/data/report/report.html (markdown: data/report/report.md)"

# The ablations of params/ablations.yaml (not part of `make repro`): trained and evaluated against the claims'
# reference into data/ablations/, then the report is rebuilt with them (data/report/report.html, "Ablations").
ablations: install
	$(BIN)/python -m flows.api $(BIN)/anavi ablations --no-progress
	$(BIN)/anavi report

test: install browser
	$(BIN)/python -m pytest -q -m "not slow and not gpu"

test-all: install browser
	$(BIN)/python -m pytest -q

bench: install
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b || exit 1; done
