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

.PHONY: test reproduce bench lint clean install

install: $(STAMP)

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install "$(TORCH_SPEC)"
	$(BIN)/python -m pip install -e ".[lstm,dev]"
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest

reproduce: $(STAMP)
	$(BIN)/sysid reproduce --out reports --store results/paper.sqlite

bench: $(STAMP)
	$(BIN)/python bench/bench_arx.py
	$(BIN)/python bench/bench_plants.py
	$(BIN)/python bench/bench_recursive.py
	$(BIN)/python bench/bench_lstm.py
	$(BIN)/python bench/bench_reproduce.py

lint: $(STAMP)
	$(BIN)/ruff check .

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache
