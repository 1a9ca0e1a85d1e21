# vip — make targets. `make help` lists them. PROFILE=quick (default) or PROFILE=paper.
SHELL := /bin/bash
PYTHON ?= python3.11
VENV ?= .venv
PY := $(VENV)/bin/python
PROFILE ?= quick
# trials per grid cell: 30 in the paper profile (trials pair across cells, so trials 0–2 are the
# paper's 3-trial study); 10 in quick, the fewest at which a paired test across 6 pilots means much
GRID_TRIALS_paper := 30
GRID_TRIALS_quick := 10
GRID_TRIALS ?= $(GRID_TRIALS_$(PROFILE))
# extra Hydra overrides for the smoke, grid and sensitivity sweeps (e.g. RUN_ARGS="trial.duration_s=2")
RUN_ARGS ?=
# synthetic population: full (34 + 31 people, ~40 s) or quick (a few people, for tests)
DATA_SIZE ?= full
MARS_DATA := outputs/data/mars/data_all.csv
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml | md5sum | cut -c1-12)
export MLFLOW_DISABLE_TELEMETRY := true

.DEFAULT_GOAL := help
.PHONY: help setup smoke reproduce test test-slow test-server bench ui server server-stop hitl-sim play data data-report models pilots grid grid-full sensitivity rules report clean

help: ## list the targets
	@grep -hE '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*## "}; {printf "  \033[36m%-12s\033[0m %s\n", $$1, $$2}'

# the installer: uv (pinned, from PyPI) resolves and installs what pip does, ~4× faster (~40 s instead of
# ~2.5 min on a fresh machine); it reads none of pip's configuration, so it is handed pip's find-links
# (where a machine keeps its CPU build of torch), and it compiles the bytecode as pip does (where
# PYTHONDONTWRITEBYTECODE is set Python never writes it later, and every process would then import the
# stack from source: 12.3 s instead of 5.7 s); INSTALLER=pip uses pip alone, and so does setup where uv fails
INSTALLER ?= uv
UV_VERSION := 0.13.15
$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "setup: $(PYTHON) not found (Python 3.11 is required)"; exit 1; }
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# torch first and exactly: the CPU build; a looser spec pulls several GB of CUDA wheels
	links=""; for f in $$($(PY) -m pip config get global.find-links 2>/dev/null); do links="$$links --find-links $$f"; done; \
	if [ "$(INSTALLER)" = uv ] && $(PY) -m pip install -q uv==$(UV_VERSION) && \
	   $(PY) -m uv pip install -q --compile-bytecode --python $(PY) $$links torch==2.13.0 && \
	   $(PY) -m uv pip install -q --compile-bytecode --python $(PY) -e ".[dev,play,server]"; then :; \
	else \
	  [ "$(INSTALLER)" = pip ] || echo "setup: uv did not install the packages; installing them with pip"; \
	  $(PY) -m pip install -q torch==2.13.0 && $(PY) -m pip install -q -e ".[dev,play,server]"; \
	fi
	@rm -f $(VENV)/.installed-* && touch $@

setup: $(STAMP) ## create .venv and install vip with its pinned dependencies

$(MARS_DATA): | $(STAMP)
	$(PY) -m vip.data.generate size=$(DATA_SIZE)

data: $(MARS_DATA) ## synthetic MARS + VIP populations in the published schema (skipped if present)

data-report: data ## calibration of the synthetic population vs the paper's Table 1, BGMM proficiency labels
	$(PY) -m vip.data.calibration
	$(PY) -m vip.data.proficiency outputs/data/mars/data_all.csv outputs/data/mars/overall_proficiency.csv

smoke: setup ## the analytic baselines: PD pilot solo and with a PD assistant, 3 seeds, 2 workers
	$(PY) -m vip.run -m experiment=smoke $(RUN_ARGS)

models: data ## train and register the DL zoo, the five RL/imitation assistants, the crash predictor
	$(PY) -m vip.train -m experiment=dl_zoo profile=$(PROFILE)
	$(PY) -m vip.train -m experiment=rl_zoo_and_crash profile=$(PROFILE)

pilots: models ## pick the MARS twins by k-means, train the VIP twins and the Good assistant instance
	$(PY) -m vip.select_pilots profile=$(PROFILE)

grid: ## the digital-twins study: 6 pilots × (21 assistants + solo), GRID_TRIALS × 30-s trials per cell
	$(PY) -m vip.run -m experiment=digital_twins trial.n_trials=$(GRID_TRIALS) profile=$(PROFILE) $(RUN_ARGS)

sensitivity: ## the answer under 11 pilot-response rules: 6 twins × 9 assistants, 10 trials per cell
	$(PY) -m vip.run -m experiment=digital_twins_sensitivity profile=$(PROFILE) $(RUN_ARGS)

rules: ## three other pilot-response rules at the grid's trials per cell (lagged 0.4 s, onset 0.4 s, REF's at 20 frames/s) → outputs/reports_rules/
	$(PY) -m vip.run -m experiment=digital_twins_sensitivity response=lagged_0.4,onset_0.4,ref_20 trial.n_trials=$(GRID_TRIALS) tracking.experiment=digital_twins_rules profile=$(PROFILE) $(RUN_ARGS)
	$(PY) -m vip.report sensitivity_experiment=digital_twins_rules out_dir=outputs/reports_rules

grid-full: ## the appendix grid (26 assistants): trains the five extra DL assistants, then runs it
	$(PY) -m vip.train -m experiment=dl_zoo_extra profile=$(PROFILE)
	$(PY) -m vip.train model=dl/mlp model.subset=good model.window_s=0 profile=$(PROFILE)
	$(PY) -m vip.run -m experiment=digital_twins_full trial.n_trials=$(GRID_TRIALS) profile=$(PROFILE) $(RUN_ARGS)

report: ## Table 1, Table 3, statistics, ranking and figures from the MLflow store → outputs/reports/
	$(PY) -m vip.report

reproduce: setup data models pilots grid sensitivity report ## the main job end to end (PROFILE=quick|paper), each step skipping what is built

# optional: pdflatex (apt-get install -y texlive-latex-base texlive-latex-recommended) lets the report
# tests compile the .tex tables; without it those tests skip
# the suite's modules spread over one process per core (pytest-xdist), each module whole in one
# process (--dist loadfile: a module's tests share its fixtures and run in their order)
PARALLEL_TESTS := -n auto --dist loadfile

test: setup ## the fast test suite, one process per core
	$(PY) -m pytest -q $(PARALLEL_TESTS)

test-slow: setup ## the slow tests too (training at real budgets, full sweeps)
	$(PY) -m pytest -q $(PARALLEL_TESTS) -m "slow or not slow"

test-server: setup ## the tracking-server test (needs PostgreSQL: apt-get install -y postgresql); a skip fails
	$(PY) -m pytest -q -rs --fail-on-skip -m server tests/test_scale_out.py

server: setup ## MLflow tracking server (PostgreSQL backend, artifacts in outputs/) on http://127.0.0.1:5000
	$(PY) -m vip.server start --root outputs --port 5000

server-stop: ## stop the tracking server and its PostgreSQL
	$(PY) -m vip.server stop --root outputs

hitl-sim: setup ## the human-subject study without people: 4 synthetic participants, both sessions, fine-tuning, report
	SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy $(PY) -m vip.hitl_sim
	$(PY) -m vip.report study=hitl_sim

play: setup ## interactive VIP for a person (joystick or arrow keys)
	$(PY) -m vip.play

bench: setup ## benchmarks: engine (wall vs network forward time), inference runtimes, data generation, per-cell analysis, real-clock loop
	$(PY) benchmarks/engine.py
	$(PY) benchmarks/inference.py --skip compile
	$(PY) benchmarks/data_generation.py
	$(PY) benchmarks/analysis.py
	SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy $(PY) benchmarks/play.py

ui: setup ## MLflow UI on http://127.0.0.1:5000 for this store, after a link to one pilot's cells by crash difference
	@$(PY) -m vip.tracking ui-url --uri sqlite:///outputs/mlflow.db --base http://127.0.0.1:5000
	MLFLOW_SERVER_ENABLE_JOB_EXECUTION=false $(VENV)/bin/mlflow ui --backend-store-uri sqlite:///outputs/mlflow.db --host 127.0.0.1 --port 5000 --workers 1

clean: ## delete generated outputs (the MLflow store, data, models, reports)
	-test -x $(PY) && $(PY) -m vip.server stop --root outputs 2>/dev/null
	rm -rf outputs/postgres outputs/server-artifacts outputs/mlflow-server.log outputs/tracking-server.json outputs/runs outputs/multirun outputs/train outputs/train-multirun outputs/mlflow.db outputs/mlartifacts outputs/data outputs/reports
