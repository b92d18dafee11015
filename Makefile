# hto-sweep: every target creates and uses the local virtual environment .venv/ itself.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export OMP_NUM_THREADS ?= 1
export OPENBLAS_NUM_THREADS ?= 1

.DEFAULT_GOAL := help
.PHONY: help install test test-fast solve sweep smoke sensitivity validate bench-convergence bench-throughput bench-resume bench-solve-speed report table figures config-reference urdf clean

help: ## list the targets
	@grep -E '^[a-zA-Z_-]+:.*?## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*?## "}; {printf "  make %-18s %s\n", $$1, $$2}'

# The project goes in after the lock, editable and without dependencies (the lock pins them
# all): dask workers, the scheduler and Slurm jobs then import `pipeline` from any folder.
# An existing .venv/ without it is updated: the stamp is older than pyproject.toml.
$(STAMP): pyproject.toml requirements.lock
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements.lock
	$(PY) -m pip install -q --no-deps -e .
	cd / && $(abspath $(PY)) -c "import pipeline.run, analysis"  # importable from outside
	touch $(STAMP)

install: $(STAMP) ## create .venv/ from the pinned lock file, then install the project into it

test: $(STAMP) ## run the whole test suite (real IPOPT solves included), one process per core
	$(PY) -m pytest -q -n auto --dist loadfile --durations=15

test-fast: $(STAMP) ## tests without the slow full-size solves
	$(PY) -m pytest -q -n auto --dist loadfile -m "not slow"

solve: $(STAMP) ## one solve: make solve ARGS="terrain=flat seed=3"
	$(PY) -m pipeline.solve $(ARGS)

sweep: $(STAMP) ## the paper's study: 200 random guesses on each of the 7 terrains (resumable)
	HTO_PROGRESS=1 $(PY) -m pipeline.run experiment=table2 $(ARGS)

smoke: $(STAMP) ## a few-minute sweep: 4 seeds on flat and ramp_up_0.1 at [11,11,11,5] nodes
	HTO_PROGRESS=1 $(PY) -m pipeline.run experiment=smoke $(ARGS)

sensitivity: $(STAMP) ## attribution study: the same seeds under named variants (guess, formulation ladder, bounds, IPOPT, Morris), then its report
	HTO_PROGRESS=1 $(PY) -m pipeline.run experiment=sensitivity $(ARGS)
	$(PY) -m analysis.sensitivity --run runs/sensitivity --out runs/sensitivity/report

VRUN ?= runs/validation
VALIDATE = MUJOCO_GL=$${MUJOCO_GL:-egl} $(PY) -m pipeline.validate robustness=true $(ARGS)
validate: $(STAMP) ## the paper's experiments in MuJoCo (flat 20 steps, 5-degree downslope 12) and stairs (10 each), with the robustness table
	HTO_PROGRESS=1 $(PY) -m pipeline.run experiment=validation paths.runs=$(patsubst %/,%,$(dir $(VRUN))) sweep.name=$(notdir $(VRUN))
	$(VALIDATE) run=$(VRUN)/level terrain=flat steps=20
	$(VALIDATE) run=$(VRUN)/level terrain=ramp_down_5deg steps=12
	$(VALIDATE) run=$(VRUN)/stair_up terrain=stair_up steps=10 gif_width=320 gif_height=240
	$(VALIDATE) run=$(VRUN)/stair_down terrain=stair_down steps=10 gif_width=320 gif_height=240
	$(PY) -m analysis.validation --run $(VRUN)

report: $(STAMP) ## tables and figures of a stored run into <run>/report/: make report RUN=runs/smoke [SEEDS=N]
	$(PY) -m analysis.report --run $(or $(RUN),runs/table2) $(if $(SEEDS),--seeds $(SEEDS))

# SEEDS=N: only seeds 0..N-1 of every terrain (a balanced snapshot of a study still running)
ANALYSIS_ARGS = --run $(or $(RUN),runs/table2) --out $(or $(OUT),$(or $(RUN),runs/table2)/report) $(if $(SEEDS),--seeds $(SEEDS))
table: $(STAMP) ## Table II of a stored run: make table RUN=runs/smoke [SEEDS=N OUT=dir]
	$(PY) -m analysis.table2 $(ANALYSIS_ARGS)

figures: $(STAMP) ## COT histograms, ECDF, walking tiles, portraits of a stored run [SEEDS=N OUT=dir]
	$(PY) -m analysis.histograms $(ANALYSIS_ARGS)
	$(PY) -m analysis.tiles $(ANALYSIS_ARGS)
	$(PY) -m analysis.portraits $(ANALYSIS_ARGS)

.PHONY: speed bench-mesh fidelity
FRUN ?= runs/fidelity
fidelity: $(STAMP) ## objective fidelity: the defaults (duration bounds, polish at x2 nodes) on 40 flat and ramp_up_0.1 seeds, then its report and issue 12's targets
	HTO_PROGRESS=1 $(PY) -m pipeline.run experiment=fidelity paths.runs=$(patsubst %/,%,$(dir $(FRUN))) sweep.name=$(notdir $(FRUN)) $(ARGS)
	$(PY) -m analysis.report --run $(FRUN)
	$(PY) bench/fidelity.py --run $(FRUN) --out $(FRUN)/report/fidelity.json

SRUN ?= runs/speed
speed: $(STAMP) ## COT against speed: 20 seeds on flat at 7 speed bounds 0.3-1.0 m/s, figure + table
	HTO_PROGRESS=1 $(PY) -m pipeline.run experiment=speed paths.runs=$(patsubst %/,%,$(dir $(SRUN))) sweep.name=$(notdir $(SRUN)) $(ARGS)
	$(PY) -m analysis.speed --run $(SRUN) --out $(SRUN)/report

MESH_ARGS ?= --terrains flat ramp_up_0.1 --seeds 20 --duration 0.01 0.4
bench-mesh: $(STAMP) ## mesh convergence: the same seeds at x0.5, x1, x2 intervals per domain -> docs/bench/mesh.json
	HTO_PROGRESS=1 $(PY) bench/mesh.py $(MESH_ARGS) $(ARGS)

bench-convergence: $(STAMP) ## convergence from random seeds, flat and ramp_up_0.1, both formulations (~1.5 h)
	$(PY) bench/convergence.py --terrain flat --formulation robust --seeds 40
	$(PY) bench/convergence.py --terrain ramp_up_0.1 --formulation robust --seeds 40
	$(PY) bench/convergence.py --terrain flat --formulation paper --seeds 20 solver.max_iter=1500
	$(PY) bench/convergence.py --terrain ramp_up_0.1 --formulation paper --seeds 6 solver.max_iter=1500

bench-throughput: $(STAMP) ## sweep speed-up of 2 workers over 1, and the problem-build share
	$(PY) bench/throughput.py --seeds 8

bench-resume: $(STAMP) ## resume cost of a complete stored run: make bench-resume RUN=runs/table2_v13_s80 ARGS=experiment=table2
	$(PY) bench/resume.py $(or $(RUN),runs/table2) $(or $(ARGS),experiment=table2)

bench-solve-speed: $(STAMP) ## a frozen tree against this one, same seeds, one run: make bench-solve-speed BEFORE=../frozen
	$(PY) bench/solve_speed.py --before $(BEFORE) --seeds 8 $(ARGS)

config-reference: $(STAMP) ## regenerate docs/config.md (every config key, default, unit, meaning) from pipeline/config.py
	$(PY) -m pipeline.reference --out docs/config.md

urdf: $(STAMP) ## export the robot as runs/amber3.urdf
	@mkdir -p runs
	$(PY) -m pipeline.model --urdf runs/amber3.urdf

clean: ## remove caches (keeps .venv/ and runs/)
	rm -rf .pytest_cache
	find . -name __pycache__ -not -path './.venv/*' -prune -exec rm -rf {} +
