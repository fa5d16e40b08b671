# Two commands on a fresh clone (README): `make run` runs the paper example, `make test` every test.
# Each creates .venv when it is missing and installs the project (editable) with the extras it
# needs. A stamp file in .venv per extras set records that install; it depends on pyproject.toml,
# setup.py and the compiled core's sources, so a change to one of them reinstalls (and rebuilds
# the extension) and nothing else does (rfc/0011-packaging.md, rfc/0008-performance.md).

PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# What a reinstall depends on: the packaging files and the compiled core's sources (cpp/), so
# that a change to the C++ rebuilds the extension (rfc/0008-performance.md).
PACKAGING := pyproject.toml setup.py $(wildcard cpp/*.cpp cpp/*.hpp cpp/*/*.cpp cpp/*/*.hpp)
# The build-system requirements of pyproject.toml, installed into .venv before the project so
# that the editable build (and with it the compiled core) runs without build isolation: against
# the very Pinocchio the package then imports, and without a second, temporary install of it.
BUILD_REQUIRES := $(shell $(PYTHON) -c "import shlex, tomllib; print(shlex.join(tomllib.load(open('pyproject.toml', 'rb'))['build-system']['requires']))")
RUN_ARGS ?=
PYTEST_ARGS ?=
# One pytest worker per core; a test file stays on one worker (its module fixtures run once).
# PYTEST_WORKERS=0 runs the suite in this one process.
PYTEST_WORKERS ?= auto
export MPLBACKEND ?= Agg

.PHONY: run test setup setup-test chromium

## run: the paper's example -> runs/paper_two_link/ (figures, report.md, view.html), rewritten
run: setup
	$(BIN)/holoforce run paper_two_link --force $(RUN_ARGS)

## test: the whole suite (unit, validation, Dask and browser tests), as CI runs it
test: setup-test chromium
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadfile $(PYTEST_ARGS)

setup: $(VENV)/.installed-run
setup-test: $(VENV)/.installed-test

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	# setuptools and wheel: `pip wheel --no-build-isolation .` in this venv (bdist_wheel)
	$(BIN)/python -m pip install --quiet --upgrade pip setuptools wheel

$(VENV)/.installed-run: $(PACKAGING) | $(BIN)/python
	$(BIN)/python -m pip install --quiet $(BUILD_REQUIRES)
	$(BIN)/python -m pip install --quiet --no-build-isolation -e .
	touch $@

# The test extras include everything `make run` needs: its stamp is renewed too.
$(VENV)/.installed-test: $(PACKAGING) | $(BIN)/python
	$(BIN)/python -m pip install --quiet $(BUILD_REQUIRES)
	$(BIN)/python -m pip install --quiet --no-build-isolation -e ".[test,dask]"
	touch $@ $(VENV)/.installed-run

# Debian's chromium for the browser tests: installed when missing and we are root with apt,
# else one line says what to run (the browser tests skip with that line as their reason).
chromium:
	@$(PYTHON) tests/browser/chromium_setup.py
