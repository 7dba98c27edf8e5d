# Two entry points: `make demo` and `make test`. Each makes its own virtual environment.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
RUN_STAMP := $(VENV)/.installed-run
DEV_STAMP := $(VENV)/.installed-dev

.PHONY: demo test lint release docs docs-serve bench bench-dqn bench-planning bench-scale bench-serve bench-serve-attack clean

# The demo needs the package and its runtime extras; the tests also the dev tools.
# uv installs them under the constraints file (in under half of pip's time: 44 s
# against 101 for `.[dev]` here). torch: where pip is pointed at wheels on disk
# through the environment (PIP_FIND_LINKS, as here: a CPU build), uv is given the
# same place (20 s against pip's 41); else pip installs it, from wherever pip's own
# configuration points, which uv does not read.
# --compile-bytecode, and compileall for qlearn's own source: where Python may not
# write bytecode (PYTHONDONTWRITEBYTECODE, as on this machine), every process would
# otherwise compile numpy, scipy and numba from source again (`import qlearn` 3.7 s
# instead of 1.3: the suite starts hundreds of processes).
INSTALL := $(BIN)/uv pip install --python $(BIN)/python --quiet -c constraints.txt --compile-bytecode
COMPILE := $(BIN)/python -m compileall -q -j 0 src
ifneq ($(PIP_FIND_LINKS),)
TORCH := UV_FIND_LINKS="$(PIP_FIND_LINKS)" $(INSTALL) torch
else
TORCH := $(BIN)/python -m pip install --quiet -c constraints.txt torch
endif

$(BIN)/uv:
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip uv

$(RUN_STAMP): pyproject.toml constraints.txt | $(BIN)/uv
	$(TORCH)
	$(INSTALL) -e '.[dqn,plot,pettingzoo]'
	$(COMPILE)
	touch $(RUN_STAMP)

$(DEV_STAMP): pyproject.toml constraints.txt | $(BIN)/uv
	$(TORCH)
	$(INSTALL) -e '.[dev]'
	$(COMPILE)
	touch $(DEV_STAMP) $(RUN_STAMP)

demo: $(RUN_STAMP)
	$(BIN)/qlearn train taxi
	@echo "The qlearn command is $(BIN)/qlearn (or run: source $(BIN)/activate; qlearn --help)"

# mypy's cache outside the tree, as uv's and the kernels' caches are: it
# checks each file by its hash, so a new clone or venv of the same code reuses it
# (3 s instead of 62 for a fresh clone here).
MYPY_CACHE_DIR ?= $(or $(XDG_CACHE_HOME),$(HOME)/.cache)/qlearn/mypy
export MYPY_CACHE_DIR

lint: $(DEV_STAMP)
	$(BIN)/ruff check src tests benchmarks examples docs/hooks
	$(BIN)/ruff format --check src tests benchmarks examples docs/hooks
	$(BIN)/mypy

# Over every core (pytest-xdist), one worker a core (two a core measured slower: the
# networks' and the Ray cluster's threads then fight for the cores); the costliest
# tests start first, and tests that share a costly fixture (the Ray cluster, the
# browser, a module's model) stay on one worker (tests/conftest.py); the slowest 15
# shown.
test: lint
	$(BIN)/pytest -q -n auto --dist loadgroup --durations=15

# What would go to PyPI: the sdist and the wheel built in an isolated environment (as
# a user's pip builds the sdist), their metadata checked, each file with its size and
# hash printed. No upload: run `twine upload dist/*` where the network allows. The
# suite checks the same archives (tests/test_wheel.py).
release: $(DEV_STAMP)
	rm -rf dist
	$(BIN)/python -m build --outdir dist
	$(BIN)/twine check --strict dist/*
	@echo "Would upload to PyPI (twine upload dist/*):"
	@cd dist && for f in *; do echo "  $$f  $$(wc -c < $$f) bytes  sha256 $$(sha256sum $$f | cut -d' ' -f1)"; done

# The documentation site (mkdocs.yml): built strictly (a warning fails it) into site/,
# or served on localhost while you edit.
docs: $(DEV_STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

docs-serve: $(DEV_STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs serve -a 127.0.0.1:8000

bench: $(RUN_STAMP)
	$(BIN)/python benchmarks/bench_taxi.py

bench-dqn: $(RUN_STAMP)
	$(INSTALL) -e '.[bench]'
	$(BIN)/python benchmarks/bench_dqn_cartpole.py

bench-planning: $(RUN_STAMP)
	$(INSTALL) -e '.[bench]'
	$(BIN)/python benchmarks/bench_planning.py

bench-scale: $(RUN_STAMP)
	$(BIN)/python benchmarks/bench_scale.py

bench-serve: $(DEV_STAMP)
	$(BIN)/python benchmarks/bench_serve.py

bench-serve-attack: $(DEV_STAMP)
	$(BIN)/python benchmarks/bench_serve_attack.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
