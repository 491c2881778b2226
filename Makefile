# Two entry points for a fresh machine: `make run` and `make test`.
# Each creates the local virtual environment .venv on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
SCENARIO ?= scenarios/thermal_birth.yaml

.PHONY: run test setup clean reproduce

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

# docs/REPRODUCTION.md: the paper's 50-roll-out convergence chain on each backend (about 15-30 min
# each on 2 cores); the small tables and figures are copied into docs/results/.
reproduce: setup
	$(BIN)/soarlab convergence --rollouts 50 --backend pointmass --out runs/paper_chain-pointmass
	$(BIN)/python -m soarlab.report.export runs/paper_chain-pointmass docs/results/paper_chain-pointmass
	$(BIN)/soarlab convergence --rollouts 50 --backend jsbsim --out runs/paper_chain-jsbsim
	$(BIN)/python -m soarlab.report.export runs/paper_chain-jsbsim docs/results/paper_chain-jsbsim

clean:
	rm -rf $(VENV) runs
