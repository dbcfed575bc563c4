# The README's two commands: `make repro` (set up, then run the whole pipeline on the embedded
# default) and `make test` (set up, then run the fast test suite). Both share the install step.
VENV   ?= .venv
PYTHON ?= python3
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.anavi-installed

export PREFECT_SERVER_ANALYTICS_ENABLED := false
export DO_NOT_TRACK := 1
export DVC_NO_ANALYTICS := 1
export PREFECT_HOME := $(CURDIR)/.prefect
export PREFECT_LOGGING_LEVEL := CRITICAL
export PATH := $(CURDIR)/$(BIN):$(PATH)

.PHONY: install repro test test-all bench clean-data

install: $(STAMP)

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[test]'
	@touch $(STAMP)

repro: install
	@test -d .dvc || $(BIN)/dvc init --quiet
	@$(BIN)/dvc config core.analytics false
	$(BIN)/dvc repro
	@echo "anavi: pipeline outputs are in data/ (plans: data/scenes/plans.png, poses: data/poses/previews.png, labels: data/labels/histogram.png, views: data/views/contact_sheet.png)"

test: install
	$(BIN)/python -m pytest -q -m "not slow and not gpu"

test-all: install
	$(BIN)/python -m pytest -q

bench: install
	$(BIN)/python benchmarks/run_all.py
