PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
MODES ?= 1 2 3
# flexible models, SLOSH:BENDING (docs/bending.md): the default vehicle's two slosh modes with one and two bending modes
BENDING ?= 2:1 2:2
# setuptools reports every editable install of a package mapped from several folders (derive/ and generated/
# are slosh.derive and slosh.generated) with an "Editable installation" information-only warning; nothing is
# wrong, so that one message is not shown
PIP := PYTHONWARNINGS="ignore:Editable installation" $(PY) -m pip

.PHONY: venv derive test sim docs

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet -e '.[dev]'
	touch $(STAMP)

derive: venv
	@$(PY) -m slosh.derive --out generated $(MODES) --bending $(BENDING)

test: venv
	$(VENV)/bin/ruff check slosh derive tests benchmarks examples
	$(PY) -m pytest -q -n 2

sim: venv
	$(VENV)/bin/slosh sim --scenario default

# the HTML documentation in build/docs/: API reference, docs/*.md, the tutorials of examples/ run in a kernel
DOCS_STAMP := $(VENV)/.installed-docs

$(DOCS_STAMP): pyproject.toml $(STAMP)
	$(PIP) install --quiet -e '.[dev,docs]'
	touch $(DOCS_STAMP)

docs: venv $(DOCS_STAMP)
	$(VENV)/bin/sphinx-build -W --keep-going -q -b html docs build/docs

.PHONY: bench
BENCH_STAMP := $(VENV)/.installed-bench

$(BENCH_STAMP): pyproject.toml $(STAMP)
	$(PIP) install --quiet -e '.[dev,bench]'
	touch $(BENCH_STAMP)

bench: venv $(BENCH_STAMP)
	$(PY) benchmarks/run.py

# the 1 000-run campaigns and the chunk sizes alone (also a section of make bench)
.PHONY: montecarlo-bench test-durations
montecarlo-bench: venv $(BENCH_STAMP)
	cd benchmarks && ../$(PY) endtoend.py

# the slowest ten tests, listed in BENCHMARKS.md by the next make bench
test-durations: venv
	uptime > benchmarks/test_durations.txt
	$(PY) -m pytest -q -n 2 --durations=10 -p no:cacheprovider | sed -n '/slowest 10/,$$p' >> benchmarks/test_durations.txt
