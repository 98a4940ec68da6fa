# shaketable-sysid — the whole set-up is `make test` and `make reproduce`.
#
# Variables a user may override:
#   PYTHON      interpreter that creates the virtual environment (default: python3)
#   VENV        where the virtual environment lives (default: .venv)
#   TORCH_SPEC  the torch requirement installed first (default: the CPU build torch==2.13.0;
#               any other spec may download a CUDA build of several GB)

PYTHON ?= python3
VENV ?= .venv
TORCH_SPEC ?= torch==2.13.0

BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: test test-fast typecheck docs serve-docs reproduce bench lint clean install

install: $(STAMP)

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

# The entry points (estimators, plants, reports) are read from the installed
# metadata, so a change to pyproject.toml reinstalls; a stale .egg-info left in
# the tree by an older install is removed first.
$(STAMP): pyproject.toml | $(BIN)/python
	rm -rf shaketable_sysid.egg-info
	$(BIN)/python -m pip install "$(TORCH_SPEC)"
	$(BIN)/python -m pip install -e ".[lstm,dev,docs,parallel]"
	touch $(STAMP)

# Everything CI runs: lint, format, types, the whole test suite, the strict docs build.
test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(MAKE) typecheck
	$(BIN)/python -m pytest
	$(MAKE) docs

# The inner loop (under 2 minutes on 2 cores): the tests not marked slow.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -m "not slow" -q

typecheck: $(STAMP)
	$(BIN)/mypy

# The documentation site (MkDocs + Material + mkdocstrings), built strictly:
# a broken reference or docstring fails the build. Output in site/.
docs: $(STAMP)
	MPLBACKEND=Agg NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

serve-docs: $(STAMP)
	MPLBACKEND=Agg NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs serve

reproduce: $(STAMP)
	$(BIN)/sysid reproduce --out reports --store results/paper.sqlite

bench: $(STAMP)
	$(BIN)/python bench/bench_arx.py
	$(BIN)/python bench/bench_plants.py
	$(BIN)/python bench/bench_recursive.py
	$(BIN)/python bench/bench_classical.py
	$(BIN)/python bench/bench_lstm.py
	$(BIN)/python bench/bench_sklearn.py
	$(BIN)/python bench/bench_replication.py
	$(BIN)/python bench/bench_threads.py
	$(BIN)/python bench/bench_reproduce.py
	$(BIN)/python bench/bench_cli.py
	$(BIN)/python bench/bench_modal.py

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

clean:
	rm -rf $(VENV) build site *.egg-info .pytest_cache .ruff_cache
