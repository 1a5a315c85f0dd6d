# exowalk: two commands do all the set-up.
#   make demo   creates .venv, installs exowalk, runs `exowalk reproduce --out results/`
#   make test   creates .venv if missing, installs the test extras, runs pytest
#   make lint   ruff (pyflakes, pycodestyle errors, isort, bugbear) and mypy (exowalk.config, .planning, .control)
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
TSTAMP := $(VENV)/.installed-test
PYTEST_WORKERS ?= 2

.PHONY: demo test lint bench install clean docs

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e .
	touch $@

$(TSTAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -q -e ".[test]"
	touch $@ $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/exowalk reproduce --out results/

test: $(TSTAMP)
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) -q

lint: $(TSTAMP)
	$(BIN)/ruff check src tests examples
	$(BIN)/mypy -p exowalk.config -p exowalk.planning -p exowalk.control

bench: $(STAMP)
	$(BIN)/exowalk bench

# make docs   the HTML API reference (pdoc) of `import exowalk` and its packages -> docs/api/
API_OUT ?= docs/api
API_MODULES := exowalk exowalk.config exowalk.planning exowalk.model exowalk.control exowalk.sim \
	exowalk.hardware exowalk.analysis exowalk.sweep
docs: $(TSTAMP)
	$(BIN)/python -m pdoc --docformat numpy -o $(API_OUT) $(API_MODULES)
	@echo "wrote $(API_OUT)/index.html"

clean:
	rm -rf $(VENV) results build src/*.egg-info .pytest_cache
