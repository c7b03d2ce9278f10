# Quick start: `make demo` (paper's 2-D scenario, plots in out/paper_2d) and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench bench-radau bench-anchor bench-run clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/blindgrasp run scenarios/paper_2d.yaml -o out/paper_2d --plots --animate

# one pytest-xdist worker per CPU (TEST_WORKERS=1: one); each xdist_group (a module's tests that
# share a module fixture, the 400 s paper_3d's) on one worker, in tests/conftest.py's order: slow first
# The suite's compile cache at -O1 (solver/cache.py FLAGS): its runs are short, the compiles dominate
# (the same numbers at any level; one back-to-back pair on the idle machine: 374 s of CPU instead of 402).
# Its FMUs at -O0 (tests/conftest.py): the FMU test files took 133 s of CPU instead of 181 at -O2 on a
# fresh cache (measured under load), the same results.
TEST_WORKERS ?= logical
test: $(STAMP)
	BLINDGRASP_OPT=-O1 $(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadgroup --no-loadscope-reorder --durations=15

bench: $(STAMP)        # every speed figure in one table (blindgrasp/bench/all.py; --quick: fewer pairs)
	$(BIN)/python -m blindgrasp.bench.all

bench-radau: $(STAMP)  # paper_2d: IDAS against scipy's Radau on the same equations
	$(BIN)/python -m blindgrasp.bench.radau

bench-anchor: $(STAMP)  # paper_2d: the project's integration vs the hand-derived DAE, rtol 1e-10 and 1e-6
	$(BIN)/python -m blindgrasp.bench.anchor

bench-run: $(STAMP)    # whole `blindgrasp run`: cold cache, warm cache, jit=false
	$(BIN)/python -m blindgrasp.bench.run

clean:
	rm -rf out build *.egg-info
