# The README's two commands: `make repro` (the pipeline) and `make test` (the tests).
# Each sets up its own virtual environment from a fresh clone.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# The torch wheel to install first. 2.13.0 is the CPU wheel on the development machines;
# elsewhere add e.g. TORCH_ARGS="--index-url https://download.pytorch.org/whl/cpu".
TORCH ?= torch==2.13.0
TORCH_ARGS ?=

.PHONY: setup repro smoke test lint bench mutate clean

setup: $(STAMP)

# torch is pinned here, for the install only: 2.13.0 is the CPU wheel that lies on this
# machine's disk; the package itself accepts any torch>=2.1.
$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q $(TORCH_ARGS) '$(TORCH)'
	$(BIN)/pip install -q -e '.[pipeline,test,minari]'
	touch $(STAMP)

repro: $(STAMP)
	$(BIN)/wmhri check-params params.yaml
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/dvc repro

# The whole pipeline on tiny parameters, in a scratch copy of the repo (what CI checks).
smoke: $(STAMP)
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/pytest tests/test_pipeline.py

lint: $(STAMP)
	$(BIN)/ruff check wmhri stages tests bench scripts
	$(BIN)/ruff format --check wmhri stages tests bench scripts

test: $(STAMP) lint
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/pytest

# Benchmarks (not tests): run after `make repro`; writes bench-results.json.
bench: $(STAMP)
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/python -m bench --pipeline

# Mutation testing of the core modules (pyproject's [tool.mutmut]; not in CI's budget,
# about an hour on 2 cores): writes mutants/ and prints the score and the survivors.
mutate: $(STAMP)
	$(BIN)/pip install -q -e '.[dev]'
	rm -rf mutants
	OMP_NUM_THREADS=1 $(BIN)/mutmut run --max-children 2 > mutants.log 2>&1 || true
	$(BIN)/python scripts/mutation_score.py

# Removes the venv and the untracked artefacts; the metrics and tables git tracks stay
# (`git checkout data` restores any that a run changed).
clean:
	rm -rf $(VENV) data/*.h5 data/controllers data/tuning data/plots/*.png
