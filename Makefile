# omni_mj: every target creates .venv on first use and reinstalls only when pyproject.toml changes.
# `make demo` installs only what the demo needs; the other targets install the test extras too.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip install --quiet --disable-pip-version-check
BASE   := $(VENV)/.installed-base
DEV    := $(VENV)/.installed-dev

.PHONY: demo test test-fast fuzz bench lint format clean

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)

$(BASE): pyproject.toml | $(VENV)/bin/python
	$(PIP) -e .
	touch $(BASE)

$(DEV): pyproject.toml | $(VENV)/bin/python
	$(PIP) -e '.[dev]'
	touch $(BASE) $(DEV)

demo: $(BASE)
	$(VENV)/bin/omni-mj demo

test: $(DEV)
	$(PY) -m pytest

test-fast: $(DEV)
	$(PY) -m pytest -m "not slow"

fuzz: $(DEV)
	OMNI_MJ_FUZZ_EXAMPLES=5000 $(PY) -m pytest tests/fuzz -p no:cacheprovider --hypothesis-show-statistics

bench: $(DEV)
	$(PY) benchmarks/run_all.py

lint: $(DEV)
	$(VENV)/bin/ruff check src tests benchmarks examples
	$(VENV)/bin/ruff format --check src tests benchmarks examples
	$(VENV)/bin/lint-imports

format: $(DEV)
	$(VENV)/bin/ruff format src tests benchmarks examples
	$(VENV)/bin/ruff check --fix src tests benchmarks examples

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache .ruff_cache
