# reposekit: `make demo` and `make test` do all set-up on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv demo test lint bench clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test,cluster]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/reposekit demo --out demo_out

test: $(STAMP)
	$(BIN)/ruff check reposekit dem tests benchmarks
	$(BIN)/python -m pytest -q -n auto --maxprocesses 4 --dist loadfile --no-loadscope-reorder

lint: $(STAMP)
	$(BIN)/ruff check reposekit dem tests benchmarks

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_measure.py
	$(BIN)/python benchmarks/scene_accuracy.py
	$(BIN)/python benchmarks/bench_dem.py
	$(BIN)/python benchmarks/bench_heap.py

clean:
	rm -rf $(VENV) demo_out .pytest_cache
