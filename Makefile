# reacharm: the two quick-start commands are `make paper` and `make test`.
# Every target sets up what it needs (virtual environment, pinned packages, FMU build) and
# is safe to run again: each step is skipped when its inputs have not changed.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= results
SETUP  := $(VENV)/.installed

.PHONY: paper test fmu docs bench bench-quick setup clean

setup: $(SETUP)

# The pinned packages (requirements.lock also pins the optional Dask extra, which
# `reacharm run --dask` and tests/test_parallel.py need), then reacharm itself.
$(SETUP): pyproject.toml requirements.lock
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q -r requirements.lock
	$(BIN)/python -m pip install -q --no-deps --no-build-isolation -e .
	touch $(SETUP)

# Build (or reuse) fmu/build/*.fmu; the build itself checks a content stamp.
fmu: $(SETUP)
	$(BIN)/reacharm build-fmu

# The main job: the paper's reaching experiments, their result files, plots, a report and the
# figure-by-figure reproduction (results/reproduction.html), with the calibrated scenarios
# (scenarios/calibrated/, made by `reacharm calibrate`) for its second verdict column and the
# studies of what the verdicts depend on (scenarios/study_*_range.yaml). The stability runs are longer than
# the reaches (each file's `stability: {t_end}`) so that one mode is left in the decay the linear
# analysis is compared with.
paper: fmu
	$(BIN)/reacharm run scenarios/paper_*.yaml scenarios/all_range.yaml --out $(OUT)
	$(BIN)/reacharm run scenarios/calibrated/*.yaml --out $(OUT)/calibrated --no-plots
	$(BIN)/reacharm study scenarios/study_short_range.yaml scenarios/study_middle_range.yaml --out $(OUT)
	$(BIN)/reacharm stability scenarios/paper_*.yaml scenarios/all_range.yaml --out $(OUT)
	$(BIN)/reacharm report $(OUT)
	$(BIN)/reacharm reproduce $(OUT)

# Rewrite the numbers the docs quote (the <!-- generated:NAME --> blocks of README.md,
# scenarios/README.md, docs/*.md) from $(OUT): run `make paper` and the workspace sweep first.
docs: $(SETUP)
	$(BIN)/python -m reacharm.outputs.docblocks $(OUT)

# The whole test suite.
test: fmu
	$(BIN)/python -m pytest -q tests

# Benchmarks (not tests): every figure is a ratio against a baseline measured in the same run,
# printed beside its goal. `make bench` takes about 8 minutes; `make bench-quick` about one.
bench: fmu
	$(BIN)/python bench/bench_engines.py --json
	$(BIN)/python bench/bench_runs.py --json
	$(BIN)/python bench/bench_job.py --json
	$(BIN)/python bench/bench_parallel.py
	$(BIN)/python bench/bench_study.py --json
	$(BIN)/python bench/bench_fmu.py
	$(BIN)/python bench/bench_batched.py

bench-quick: fmu
	$(BIN)/python bench/bench_engines.py --quick
	$(BIN)/python bench/bench_runs.py --quick

clean:
	rm -rf fmu/build $(OUT)
