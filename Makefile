PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
MODES ?= 1 2 3

.PHONY: venv derive test sim

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

derive: venv
	@$(PY) -m slosh.derive --out generated $(MODES)

test: venv
	$(VENV)/bin/ruff check slosh derive tests benchmarks
	$(PY) -m pytest -q

sim: venv
	$(PY) -m slosh sim --scenario default

.PHONY: bench
BENCH_STAMP := $(VENV)/.installed-bench

$(BENCH_STAMP): pyproject.toml $(STAMP)
	$(PY) -m pip install --quiet -e '.[dev,bench]'
	touch $(BENCH_STAMP)

bench: venv $(BENCH_STAMP)
	$(PY) benchmarks/run.py

# the 1 000-run campaign and the chunk sizes alone (also a section of make bench)
.PHONY: montecarlo-bench test-durations
montecarlo-bench: venv $(BENCH_STAMP)
	cd benchmarks && ../$(PY) endtoend.py

# the slowest ten tests, listed in BENCHMARKS.md by the next make bench
test-durations: venv
	uptime > benchmarks/test_durations.txt
	$(PY) -m pytest -q --durations=10 -p no:cacheprovider | sed -n '/slowest 10/,$$p' >> benchmarks/test_durations.txt
