# drivenvh developer commands. Everything runs inside .venv (created on first use).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP_RUN := $(VENV)/.installed-run
STAMP_DEV := $(VENV)/.installed-dev

.PHONY: demo test test-fast fuzz lint typecheck generate bench bench-compare paper golden scenarios install clean defaults

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# pip builds the compiled kernels (setup.py: numba -> LLVM object -> C extension, about a minute),
# so the CLI starts without numba. Without a C compiler the install still succeeds and drivenvh
# compiles the kernels with numba at first use. A kernel edit re-runs the install (rebuild).
KERNEL_SOURCES := setup.py $(wildcard drivenvh/solvers/*.py)

$(STAMP_RUN): pyproject.toml $(KERNEL_SOURCES) | $(BIN)/python
	$(BIN)/pip install --quiet -e .
	touch $@

$(STAMP_DEV): pyproject.toml $(KERNEL_SOURCES) | $(BIN)/python
	$(BIN)/pip install --quiet -e ".[dev]"
	touch $@ $(STAMP_RUN)

install: $(STAMP_RUN)

## make demo: install and run the main job on a bundled example
demo: $(STAMP_RUN)
	$(BIN)/drivenvh validate scenarios/*.yaml scenarios/sweeps/*.yaml
	$(BIN)/drivenvh rattle scenarios/rattle-baseline.yaml

## make test: install dev extras, type-check drivenvh/ and run the whole test suite
test: $(STAMP_DEV) typecheck
	$(BIN)/python -m pytest -q

## make typecheck: mypy on drivenvh/ (configuration in pyproject.toml)
typecheck: $(STAMP_DEV)
	$(BIN)/python -m mypy

## make generate: rewrite generated code (drivenvh/solvers/_cascade_generated.py, _rk4_star.py, _rk4_chain.py) from its generators
generate: $(STAMP_DEV)
	$(BIN)/python tools/gen_cascade_kernels.py
	$(BIN)/python tools/gen_star_kernels.py
	$(BIN)/python tools/gen_chain_kernels.py

test-fast: $(STAMP_DEV)
	$(BIN)/python -m pytest -q -m "not slow"

## make fuzz: 2000 mutated inputs, each validated and every valid one run (forked, capped); prints the counts
fuzz: $(STAMP_DEV)
	$(BIN)/python tests/fuzzing.py --cases 2000

lint: $(STAMP_DEV)
	$(BIN)/ruff check drivenvh tests bench

scenarios: $(STAMP_RUN)
	$(BIN)/drivenvh validate scenarios/*.yaml scenarios/sweeps/*.yaml scenarios/paper/*.yaml scenarios/paper/sweeps/*.yaml

## make golden: rewrite tests/golden/*.json from the current code (only for a deliberate physics change)
golden: $(STAMP_DEV)
	$(BIN)/python -m tests.golden.cases

## make paper: run the paper's studies (scenarios/paper/), write paper/REPORT.md and paper/figures/
paper: $(STAMP_DEV)
	$(BIN)/python paper/make_paper.py

bench: $(STAMP_DEV)
	$(BIN)/python bench/bench_rattle.py
	$(BIN)/python bench/bench_tipin.py

## make bench-compare REV=<commit>: that revision against this tree, timed in alternation in one run
bench-compare: $(STAMP_DEV)
	@test -n "$(REV)" || { echo "usage: make bench-compare REV=<commit> [ROUNDS=15] [WORKDIR=dir kept for reuse]"; exit 2; }
	$(BIN)/python bench/bench_revisions.py --old $(REV) --rounds $(or $(ROUNDS),15) $(if $(WORKDIR),--workdir $(WORKDIR))

clean:
	rm -f drivenvh/solvers/_aot*.so drivenvh/solvers/_rattle_aot*.so
	rm -rf results .pytest_cache .ruff_cache build *.egg-info
	find . -name __pycache__ -type d -prune -exec rm -rf {} +

## make defaults: refresh the packaged default scenarios from scenarios/
defaults:
	cp scenarios/engine-i4-gasoline.yaml drivenvh/defaults/engine.yaml
	cp scenarios/rattle-baseline.yaml drivenvh/defaults/rattle.yaml
	cp scenarios/rattle-baseline.yaml drivenvh/defaults/threshold.yaml
	cp scenarios/tipin-2nd-gear.yaml drivenvh/defaults/tipin.yaml
	cp scenarios/runup-baseline.yaml drivenvh/defaults/runup.yaml
	cp scenarios/network-branched.yaml drivenvh/defaults/modes.yaml
