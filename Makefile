# Two commands for a new user: `make run` (quick leaderboard / main demo) and `make test`.
# Both create or update .venv idempotently: pip runs only when pyproject.toml or constraints.txt changed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: run test test-slow test-all lint format bench venv clean demo leaderboard-full leaderboard-assembly leaderboard-production leaderboard-sensing leaderboard-perception leaderboard-panda

venv: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[rl,assets,dev,ray,dm,data,video,arm]"
	@touch $(STAMP)

# The main job: a quick leaderboard (5 trials per operation, all tasks and strategies, ~7 min on 2 cores),
# held against the committed full protocol (how far each rate is from it, and the order per task).
run: $(STAMP)
	$(BIN)/connector-envs leaderboard --trials 5 --workers 2 --out out/leaderboard --reference baselines/leaderboard-full

# The full protocol of the paper (100 trials per operation, 21 200 trials); resumes the committed baselines/ run.
# Measured 1 h 13 min on 2 cores before each trial had a confined process of its own (docs/benchmarks.md); the plan
# printed first estimates it with that.
leaderboard-full: $(STAMP)
	$(BIN)/connector-envs leaderboard --trials 100 --workers 2 --out baselines/leaderboard-full

leaderboard-production: $(STAMP)
	$(BIN)/connector-envs leaderboard --protocol production --trials 100 --workers 2 --out baselines/leaderboard-production

leaderboard-sensing: $(STAMP)
	$(BIN)/connector-envs leaderboard --protocol sensing --trials 100 --workers 2 --out baselines/leaderboard-sensing

leaderboard-perception: $(STAMP)
	$(BIN)/connector-envs leaderboard --protocol perception --trials 100 --workers 2 --out baselines/leaderboard-perception

# The paper level with the Franka Panda instead of the floating gripper (a protocol of its own).
leaderboard-panda: $(STAMP)
	$(BIN)/connector-envs leaderboard --set robot=panda --trials 100 --workers 2 --out baselines/leaderboard-panda

# Every task's whole assembly as one episode (the tasks named: the folder's first run held two of them).
leaderboard-assembly: $(STAMP)
	$(BIN)/connector-envs leaderboard --track assembly --tasks chair shoe_shelf plane lego_figure --trials 100 --workers 2 --out baselines/assembly-paper

demo: $(STAMP)
	$(BIN)/connector-envs demo --out out/demo

test: $(STAMP)
	$(BIN)/python -m pytest -q

# Long tests; pytest exits 5 when a selection holds no test, which is not a failure here.
test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow; rc=$$?; if [ $$rc -eq 5 ]; then echo "no slow tests selected"; exit 0; fi; exit $$rc

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -m ""

lint: $(STAMP)
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff check --fix . && $(BIN)/ruff format .

bench: $(STAMP)
	$(BIN)/python benchmarks/alignment.py
	$(BIN)/python benchmarks/env_speed.py

clean:
	rm -rf $(VENV) build dist *.egg-info out
