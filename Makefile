# Two entry points: `make demo` and `make test`. Each makes its own virtual environment.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
RUN_STAMP := $(VENV)/.installed-run
DEV_STAMP := $(VENV)/.installed-dev

.PHONY: demo test lint bench bench-dqn bench-planning bench-scale bench-serve clean

# The demo needs the package and its runtime extras; the tests also the dev tools.
$(RUN_STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[dqn,plot,pettingzoo]'
	touch $(RUN_STAMP)

$(DEV_STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[dev]'
	touch $(DEV_STAMP) $(RUN_STAMP)

demo: $(RUN_STAMP)
	$(BIN)/qlearn train taxi
	@echo "The qlearn command is $(BIN)/qlearn (or run: source $(BIN)/activate; qlearn --help)"

lint: $(DEV_STAMP)
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/ruff format --check src tests benchmarks examples
	$(BIN)/mypy

# Over every core (pytest-xdist); tests that share a costly fixture (the Ray cluster, the
# browser, a module's model) stay on one worker (tests/conftest.py); the slowest 15 shown.
test: lint
	$(BIN)/pytest -q -n auto --dist loadgroup --durations=15

bench: $(RUN_STAMP)
	$(BIN)/python benchmarks/bench_taxi.py

bench-dqn: $(RUN_STAMP)
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[bench]'
	$(BIN)/python benchmarks/bench_dqn_cartpole.py

bench-planning: $(RUN_STAMP)
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[bench]'
	$(BIN)/python benchmarks/bench_planning.py

bench-scale: $(RUN_STAMP)
	$(BIN)/python benchmarks/bench_scale.py

bench-serve: $(DEV_STAMP)
	$(BIN)/python benchmarks/bench_serve.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
