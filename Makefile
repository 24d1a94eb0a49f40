# omni_mj: every target creates .venv on first use and reinstalls only when the lock changes.
# Every install is the committed lock, hash-checked: `make demo` installs requirements.lock (what
# the demo needs), the other targets requirements-dev.lock (the test and lint tools too); omni_mj
# itself goes in editable, without dependencies and without build isolation (its build backend is
# in the lock). `make lock` re-resolves both locks from pyproject.toml's ranges.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip install --quiet --disable-pip-version-check
BASE   := $(VENV)/.installed-base
DEV    := $(VENV)/.installed-dev

.PHONY: demo test test-fast fuzz bench lint format clean lock

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)

LOCK_FLAGS := --quiet --generate-hashes --allow-unsafe --strip-extras --no-emit-index-url \
              --no-emit-find-links --all-build-deps

$(BASE): pyproject.toml requirements.lock | $(VENV)/bin/python
	$(PIP) --require-hashes -r requirements.lock
	$(PIP) --no-deps --no-build-isolation -e .
	touch $(BASE)

$(DEV): pyproject.toml requirements-dev.lock | $(VENV)/bin/python
	$(PIP) --require-hashes -r requirements-dev.lock
	$(PIP) --no-deps --no-build-isolation -e .
	touch $(BASE) $(DEV)

# The dev lock first (every extra), then the base lock constrained to the same versions.
lock: $(DEV)
	$(VENV)/bin/pip-compile $(LOCK_FLAGS) --extra dev -o requirements-dev.lock pyproject.toml
	$(VENV)/bin/pip-compile $(LOCK_FLAGS) -c requirements-dev.lock -o requirements.lock pyproject.toml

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
	$(VENV)/bin/mypy

format: $(DEV)
	$(VENV)/bin/ruff format src tests benchmarks examples
	$(VENV)/bin/ruff check --fix src tests benchmarks examples

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache .ruff_cache .mypy_cache
