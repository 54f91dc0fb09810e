# Quick start: `make demo` and `make test`. Both create .venv if it is missing.
# The install step also compiles the numba kernels into numba's on-disk cache
# (python -m ermtrace.warmup), so no run pays the first-run compilation.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv demo test test-long test-min lint bench fuzz clean reproduce

# numba keys its cache on each source file's modification time, so a checkout, merge
# or edit that touches a file with kernels makes the next run recompile all of that
# file's kernels (tens of seconds for c45), and it does not notice when a kernel it
# calls from another file changed (it would keep running the old callee). WARM re-runs
# the warm-up whenever one of those files is newer than the last warm-up, after
# dropping the cache of every folder holding a changed file. Every file with kernels
# lives in a learner's package (ermtrace/learners/<learner>/, e.g. c45/tree.py,
# nbc/loess.py), and a kernel calls kernels of its own package only.
KERNEL_SOURCES := $(wildcard ermtrace/learners/*/*.py)
WARM := $(VENV)/.warm

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

$(WARM): $(STAMP) $(KERNEL_SOURCES)
	rm -f $(foreach d,$(sort $(dir $(filter %.py,$?))),$(d)__pycache__/*.nbi $(d)__pycache__/*.nbc)
	$(BIN)/python -m ermtrace.warmup
	touch $(WARM)

venv: $(WARM)

demo: $(WARM)
	bash scripts/demo.sh

test: $(WARM)
	bash scripts/test.sh

# The long tests `make test` leaves out (@pytest.mark.long: literal-ERM properties with
# the real learners, sweep resumption and worker counts, the tiny reproduction; a few
# minutes on 2 cores). CI runs both (.ci/run).
test-long: $(WARM)
	bash scripts/test-long.sh

# The suite against the lowest supported dependency versions (constraints/minimum.txt),
# in its own .venv-min; slow the first time. Run it when a lower bound changes.
test-min:
	bash scripts/test-min.sh

lint: $(WARM)
	$(BIN)/ruff check ermtrace simgen tests bench
	$(BIN)/ruff format --check ermtrace simgen tests bench scripts
	$(BIN)/mypy

bench: $(WARM)
	$(BIN)/python -m bench

# The whole hostile-input corpus (600+ cases x inspect/analyze/convert, one to three hours on
# 2 shared cores; docs/robustness.md); `make test` runs a quick subset of it in-process.
# The property fuzzing at length: HYPOTHESIS_PROFILE=fuzz-long pytest tests/fuzz/test_properties.py
fuzz: $(WARM)
	$(BIN)/python -m tests.fuzz.run --out fuzz_out

clean:
	rm -rf $(VENV) .venv-min build *.egg-info demo_out

# The paper's section 6 at full size (hours; resumable): scripts/reproduce.sh, docs/reproduction.md.
reproduce: $(WARM)
	bash scripts/reproduce.sh
