# mscvp_lit developer commands. `make install` then `make test`.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
# CPU build by default; GPU users: make install TORCH_SPEC="torch==2.13.0 --index-url https://download.pytorch.org/whl/cu128"
TORCH_SPEC ?= torch==2.13.0
BENCH ?=
export WANDB_MODE ?= offline

.PHONY: install test test-learning test-all lint format smoke bench clean

install:
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install $(TORCH_SPEC)
	$(PY) -m pip install -e ".[dev]"

# the suite in parallel worker processes (pytest-xdist), one per core, the cores shared between them
# (tests/conftest.py); TEST_WORKERS=0 runs it in this process alone
TEST_WORKERS ?= auto
test:
	$(PY) -m pytest -q -m "not slow and not gpu" -n $(TEST_WORKERS) --dist loadscope --durations=15

# the main job trained and tested against the untrained network, and the real-data pretraining learning
# to match (its source-view ablation: the main job's scenes cannot show it); ~10 min on two idle cores; CI runs it
test-learning:
	$(PY) -m pytest -q tests/test_app_run.py::test_main_job_learns tests/test_pretrain_matching.py

test-all:
	$(PY) -m pytest -q

lint:
	$(VENV)/bin/ruff check src tests bench
	$(VENV)/bin/ruff format --check src tests bench
	$(VENV)/bin/mypy

format:
	$(VENV)/bin/ruff format src tests bench
	$(VENV)/bin/ruff check --fix src tests bench

smoke:
	$(PY) -m mscvp_lit debug=smoke hydra.run.dir=outputs/smoke

bench:
	$(PY) -m bench --out bench/results.json $(if $(BENCH),--only $(BENCH),)

clean:
	rm -rf outputs multirun .pytest_cache .ruff_cache .mypy_cache dist build bench/results.json
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
