# Every target creates and uses the local virtual environment .venv by itself.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint typecheck bench openapi clean

# The compiled engine's sources too: an edit of native/ rebuilds it (pip install -e).
$(STAMP): pyproject.toml $(wildcard native/*.cpp native/*.hpp native/CMakeLists.txt)
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/agv-planner serve

lint: $(STAMP)
	$(BIN)/ruff check app tests $(wildcard bench)

typecheck: $(STAMP)
	$(BIN)/mypy

test: $(STAMP) lint typecheck
	$(BIN)/python -m pytest -n 2 --dist loadfile

bench: $(STAMP)
	$(BIN)/python bench/run_all.py

openapi: $(STAMP)
	$(BIN)/agv-planner export-openapi

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
