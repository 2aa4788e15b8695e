# Set-up is part of every target: each creates .venv and installs into it when needed.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
BENCH_STAMP := $(VENV)/.installed-bench-stamp
OUT    ?= out

.PHONY: demo test soak bench bench-long lint clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# The headline mission end to end: a real amsim process, the mission uploaded by amgcs over
# MAVLink, armed, AUTO, followed to the end; a Rerun recording, a .tlog and a per-leg summary.
# The vehicle's state store is $(OUT)/state, wiped at start: the demo never depends on what a
# user stored in ~/.local/state/amsim, and leaves what it uploaded in $(OUT)/state/sysid-1/.
DEMO_SPEEDUP ?= 20
DEMO_PORT    ?= 14590
DEMO_MISSION ?= missions/fly_sail_drive.plan

demo: $(STAMP)
	@mkdir -p $(OUT)
	$(VENV)/bin/amsim paper --csv $(OUT)/paper --rrd $(OUT)/paper.rrd
	@echo "amsim run --speedup $(DEMO_SPEEDUP) (log in $(OUT)/demo-amsim.log); amgcs fly $(DEMO_MISSION)"
	@$(VENV)/bin/amsim run --speedup $(DEMO_SPEEDUP) --tcp off --state $(OUT)/state --wipe \
	    --out udpout:127.0.0.1:$(DEMO_PORT) > $(OUT)/demo-amsim.log 2>&1 & pid=$$!; \
	  trap 'kill $$pid 2>/dev/null; wait $$pid 2>/dev/null' EXIT; \
	  $(VENV)/bin/amgcs --connect udpin:127.0.0.1:$(DEMO_PORT) --timeout 60 \
	    fly $(DEMO_MISSION) --save $(OUT)/demo.rrd --tlog $(OUT)/demo.tlog
	@echo "recordings: $(OUT)/demo.rrd (rerun $(OUT)/demo.rrd), $(OUT)/paper.rrd; telemetry log $(OUT)/demo.tlog"

lint: $(STAMP)
	$(VENV)/bin/ruff check .

# 4 processes on CI's 2 cores, a test file per process (module fixtures stay shared; most
# tests wait on a simulation running at a speed-up, not on the CPU); the files in collection
# order, the slowest first (tests/conftest.py, SLOW_FILES_FIRST), not xdist's reordering by
# test count, which left the few-test slow files to the end; TEST_JOBS=0 runs serially;
# the 25 slowest tests are listed at the end (where the suite's time goes)
TEST_JOBS ?= 4
test: $(STAMP) lint
	$(VENV)/bin/pytest -q -n $(TEST_JOBS) --dist loadfile --no-loadscope-reorder --durations=25

# the long runs: an hour of sim time at 50x with a looping mission (AMSIM_SOAK_SIM_S), 100
# lossy-link trials at 30 % loss, 10^6 fuzzed frames, 200 kill -9 during state store writes
# (AMSIM_SOAK_KILLS)
soak: $(STAMP)
	$(VENV)/bin/pytest -q -s -m soak tests/

$(BENCH_STAMP): $(STAMP) pyproject.toml
	$(PY) -m pip install --quiet -e '.[test,bench]'
	touch $(BENCH_STAMP)

# figures kept in benchmarks/RESULTS.md; --speedup 1 drift over 60 s (bench-long: 10 min)
bench: $(BENCH_STAMP)
	$(PY) benchmarks/run.py

bench-long: $(BENCH_STAMP)
	SPEEDUP_DRIFT_S=600 $(PY) benchmarks/run.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .ruff_cache
