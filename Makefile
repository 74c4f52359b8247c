# The two set-up commands of the README. Both create the virtual environment on first use.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
OUT ?= results/demo
# The suite runs on two pytest-xdist workers with one numba/BLAS thread each: two processes of
# single-threaded numerics use both cores without oversubscribing them.
TEST_ENV := NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1

.PHONY: demo test lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@ $(VENV)/.installed

## demo: set up and run the main job
demo: $(VENV)/.installed
	$(BIN)/electrolocation run tunnel --out $(OUT)

## test: set up with the test extras and run lint, the layer contract and the whole suite
test: $(VENV)/.installed-test
	$(BIN)/ruff check src tests benchmarks tools examples
	$(BIN)/lint-imports
	$(TEST_ENV) $(BIN)/python -m pytest -q -n 2

lint: $(VENV)/.installed-test
	$(BIN)/ruff check src tests benchmarks tools examples
	$(BIN)/lint-imports

bench: $(VENV)/.installed
	$(BIN)/python benchmarks/bench_tunnel_images.py

clean:
	rm -rf $(VENV) results .pytest_cache .ruff_cache
