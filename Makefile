# The README's two commands: `make demo` (main job) and `make test`. Both set up everything.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
SYSTEM_STAMP := $(VENV)/.system

.PHONY: demo test lint setup system bench clean

setup: $(STAMP) $(SYSTEM_STAMP)

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	@# The CPU build of torch first, so no dependency range can pull a CUDA build.
	$(BIN)/python -m pip install -q --disable-pip-version-check "torch==2.13.0"
	$(BIN)/python -m pip install -q --disable-pip-version-check -e ".[dev]"
	@touch $@

$(SYSTEM_STAMP): scripts/setup_system.sh
	@test -x $(BIN)/python || $(PY) -m venv $(VENV)
	bash scripts/setup_system.sh
	@touch $@

system:
	bash scripts/setup_system.sh

demo: setup
	$(BIN)/python -m maniskill_hybrid.demo

test: setup
	$(BIN)/python -m pytest

lint: setup
	$(BIN)/ruff check maniskill_hybrid hybrid_agents tests benchmarks

bench: setup
	$(BIN)/python benchmarks/env_throughput.py

clean:
	rm -rf $(VENV) build dist *.egg-info
