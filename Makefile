# Two entry points for a fresh machine: `make run` and `make test`.
# Each creates the local virtual environment .venv on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
SCENARIO ?= scenarios/thermal_birth.yaml

.PHONY: run test lint setup clean

$(BIN)/soarlab: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test]"
	@touch $@

setup: $(BIN)/soarlab

run: setup
	$(BIN)/soarlab run $(SCENARIO)

test: setup
	$(BIN)/ruff check soarlab tests benchmarks
	$(BIN)/ruff format --check --quiet soarlab tests benchmarks
	$(BIN)/pytest -q

clean:
	rm -rf $(VENV) runs
