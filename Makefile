# Two commands do all the set-up: `make test` and `make train`. Both create .venv and install the
# pinned versions from constraints.txt when needed (torch is pinned to the CPU build 2.13.0).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: test test-fast train benchmark lint clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e ".[dev,benchmark]"
	touch $(STAMP)

test: $(STAMP)  ## the whole suite, slow tests included
	$(PY) -m ruff check .
	$(PY) -m pytest -q

test-fast: $(STAMP)  ## skip the tests marked slow or integration (child processes, pools, Ray): under 2 min on 2 cores
	$(PY) -m pytest -q -m "not slow and not integration"

train: $(STAMP)  ## the main job: PPO with the defaults, ending in a results table
	$(PY) train/ppo.py

benchmark: $(STAMP)
	$(PY) train/benchmark.py

lint: $(STAMP)
	$(PY) -m ruff check .

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis
