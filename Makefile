# aquajax: two commands on a fresh machine (Python 3.11 is all it needs).
#   make run        set up .venv if missing, install, train the default experiment, print where the outputs are
#   make test       same set-up, then the fast tier: in-process tests on small shapes, spread over the
#                   cores by pytest-xdist (TEST_WORKERS=auto: one worker per core; 4.2 min on 2 quiet cores)
# and the others:
#   make test-all   make test, then make test-e2e: the whole suite, no test run twice (what .ci/run runs)
#   make test-e2e   the tests make test leaves out: e2e (each starts a process: the command lines, kill and
#                   resume, the launchers, the notebooks, the study's and bench's pinned workers) and slow
#                   (long in process: science checks, 10 s or more of compilation); test-slow: the slow ones
#   make setup      create .venv and install the locked versions (requirements.lock), then aquajax itself
#   make bench      aquajax-bench;  make repro  the paper's study (scripts/repro.sh);  make lint  ruff
#   make clean      remove outputs/, multirun/ and pytest's cache
# ARGS passes arguments on: `make run ARGS="system=tank"`, `make test ARGS="-k cli -x"`.
# The set-up reruns whenever requirements.lock or pyproject.toml changes.
PYTHON ?= $(shell command -v python3.11 || echo python3)
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.aquajax-installed
ARGS   ?=
MDPS   ?= tracking literal authors_code
TEST_WORKERS ?= auto
# pytest with the slowest 15 tests listed; exit 5 (it selected no test) fails, with a line saying so
pytest = $(BIN)/python -m pytest --durations=15 $(1) $(ARGS) \
	|| { rc=$$?; test $$rc -ne 5 || echo "make $@: pytest selected no test (exit 5)" >&2; exit $$rc; }

.PHONY: setup run test test-all test-e2e test-slow bench repro lint clean

$(STAMP): requirements.lock pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps -e .
	@$(BIN)/python -m pip check || { echo "requirements.lock does not cover pyproject.toml's dependencies: regenerate it (see its header)"; exit 1; }
	@touch $(STAMP)

setup: $(STAMP)

run: $(STAMP)
	$(BIN)/aquajax-train $(ARGS)

test: $(STAMP)
	$(call pytest,-m "not e2e and not slow" -n $(TEST_WORKERS))

# one test at a time: its tests start processes (pinned to cores, killed on purpose) that workers would crowd
test-e2e: $(STAMP)
	$(call pytest,-m "e2e or slow")

test-all: test test-e2e

test-slow: $(STAMP)
	$(call pytest,-m slow)

bench: $(STAMP)
	$(BIN)/aquajax-bench $(ARGS)

repro: $(STAMP)
	scripts/repro.sh $(MDPS)

lint: $(STAMP)
	$(BIN)/ruff check aquajax tests scripts

clean:
	rm -rf outputs multirun .pytest_cache
