# make run  : set up .venv if needed, migrate the SQLite database, serve on 127.0.0.1:8000
#             (PORT=8001 for another port) for local development without API keys
#             (RUN_AUTH=on to require them)
# make test : set up .venv if needed, run the whole test suite on SQLite, then on PostgreSQL
# make lint : ruff, ruff format --check, mypy, hadolint

PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_POSTGRES_URL ?= postgresql+psycopg://postgres@127.0.0.1:5432/test
PYTEST_ARGS ?=
# test processes of each pass (pytest-xdist; 0 runs the suite in make's own pytest process)
PYTEST_WORKERS ?= 2
# make run is for local development: GSFIXATOR_AUTH=off (production refuses it) unless RUN_AUTH=on
RUN_AUTH ?= off
PORT ?= 8000

.PHONY: run test test-sqlite test-postgres lint install

install: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $@

run: $(STAMP)
	$(BIN)/gsfixator migrate
	GSFIXATOR_AUTH=$(RUN_AUTH) $(BIN)/gsfixator serve --port $(PORT)

test: test-sqlite test-postgres

test-sqlite: $(STAMP)
	env -u GSFIXATOR_TEST_DATABASE_URL $(BIN)/pytest -n $(PYTEST_WORKERS) $(PYTEST_ARGS)

test-postgres: $(STAMP)
	GSFIXATOR_TEST_DATABASE_URL='$(TEST_POSTGRES_URL)' $(BIN)/pytest -n $(PYTEST_WORKERS) $(PYTEST_ARGS)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy gsfixator_core service
	$(BIN)/hadolint Dockerfile
