# The two commands of the README: `make demo` and `make test`. Each creates .venv on first use.
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python

.PHONY: demo test test-all bench mutants clean

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $@

demo: $(VENV)/.installed
	$(VENV)/bin/busopt simulate
	$(VENV)/bin/busopt study paper

# -n auto: one pytest worker per core; --dist loadfile keeps a file on one worker, so a module's
# fixtures (a fast study, a design run) are built once.
test: $(VENV)/.installed
	$(PY) -m pytest -q -m "not slow" -n auto --dist loadfile

test-all: $(VENV)/.installed
	$(PY) -m pytest -q -n auto --dist loadfile

bench: $(VENV)/.installed
	$(PY) benchmarks/bench_simulate.py
	$(PY) benchmarks/bench_work_precision.py --save runs/bench/work_precision.json
	$(PY) benchmarks/bench_stacked.py
	$(PY) benchmarks/bench_comfort.py
	$(PY) benchmarks/bench_optimize.py
	$(PY) benchmarks/bench_halfcar4.py
	$(PY) benchmarks/bench_sensitivity.py
	$(PY) benchmarks/bench_sensitivity_global.py
	$(PY) benchmarks/bench_ride.py
	$(PY) benchmarks/bench_filtered.py
	$(PY) benchmarks/bench_filtered_work_precision.py --plot runs/bench/work_precision_filtered.png
	$(PY) benchmarks/bench_speed_limit.py
	$(PY) benchmarks/bench_sobol_stacked.py
	$(PY) benchmarks/bench_humps.py --case ratio --case one_limit
	$(PY) benchmarks/bench_sweep.py

# Mutation testing (slow, not in CI): cosmic-ray mutates the module in mutation.toml one change at a
# time IN PLACE (each mutant reverted after its run; do not edit the tree meanwhile) and runs the
# fast oracle tests on each in a fresh process. The survivors are listed at the end.
mutants: $(VENV)/.installed
	$(PY) -m pip install --quiet -e '.[test,mutation]'
	rm -f mutants.sqlite
	$(VENV)/bin/cosmic-ray init mutation.toml mutants.sqlite
	$(VENV)/bin/cosmic-ray baseline mutation.toml
	$(VENV)/bin/cosmic-ray exec mutation.toml mutants.sqlite
	$(VENV)/bin/cr-report mutants.sqlite --show-pending | tail -n 40

clean:
	rm -rf $(VENV) build *.egg-info
