# aquajax: two commands on a fresh machine (Python 3.11 is all it needs).
#   make run    set up .venv if missing, install, train the default experiment, print where the outputs are
#   make test   same set-up, then the whole test suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.aquajax-installed
ARGS   ?=
MDPS   ?= tracking literal authors_code

.PHONY: setup run test test-slow bench repro lint clean

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

setup: $(STAMP)

run: $(STAMP)
	$(BIN)/aquajax-train $(ARGS)

test: $(STAMP)
	$(BIN)/python -m pytest

test-slow: $(STAMP)
	$(BIN)/python -m pytest -m slow

bench: $(STAMP)
	$(BIN)/aquajax-bench $(ARGS)

repro: $(STAMP)
	scripts/repro.sh $(MDPS)

lint: $(STAMP)
	$(BIN)/ruff check aquajax tests scripts

clean:
	rm -rf outputs multirun .pytest_cache
