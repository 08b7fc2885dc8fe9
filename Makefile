# Every target creates and uses the local virtual environment .venv by itself.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test test-js vda-agvs lint typecheck bench openapi clean

# The compiled engine's sources too: an edit of native/ rebuilds it (pip install -e).
$(STAMP): pyproject.toml $(wildcard native/*.cpp native/*.hpp native/CMakeLists.txt)
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# `make run` keeps the service's state in this file (git-ignored) and restores it on the
# next start; `AGV_STATE_PATH= make run` keeps it in memory only.
AGV_STATE_PATH ?= .state/agv-planner.sqlite

run: $(STAMP)
	AGV_STATE_PATH='$(AGV_STATE_PATH)' $(BIN)/agv-planner serve

lint: $(STAMP)
	$(BIN)/ruff check app tests $(wildcard bench)

typecheck: $(STAMP)
	$(BIN)/mypy

# Tests marked `alone` time two threads side by side: they run after the others, by
# themselves, since a busy second worker would serialise them.
test: $(STAMP) lint typecheck test-js vda-agvs
	$(BIN)/python -m pytest -n 2 --dist loadfile -m "not alone"
	$(BIN)/python -m pytest -m alone

# The web view's modules (app/static/js) with Node's own test runner: Node alone, no npm.
NODE ?= node
test-js:
	@command -v $(NODE) >/dev/null 2>&1 || { echo "make: '$(NODE)' not found: the web view's tests need Node.js 18 or later (apt-get install nodejs)" >&2; exit 1; }
	$(NODE) --test tests/web/js/*.test.mjs

# The third-party virtual AGVs of the VDA 5050 tests (npm vda-5050-lib, pinned by the lock
# file): `npm ci` once, again when the lock file changes. Without npm the tests that need
# them say so and are skipped.
VDA_AGVS := tests/vda5050/agvs
vda-agvs:
	@if command -v npm >/dev/null 2>&1; then \
		[ $(VDA_AGVS)/node_modules/.package-lock.json -nt $(VDA_AGVS)/package-lock.json ] || \
		(cd $(VDA_AGVS) && npm ci --no-audit --no-fund); \
	else echo "make: npm not found: the VDA 5050 end-to-end tests will be skipped (apt-get install npm)" >&2; fi

bench: $(STAMP)
	$(BIN)/python bench/run_all.py

openapi: $(STAMP)
	$(BIN)/agv-planner export-openapi

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
