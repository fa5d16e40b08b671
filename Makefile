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
comma := ,

.PHONY: run test setup setup-test chromium

## run: the paper's example -> runs/paper_two_link/ (figures, report.md, view.html), rewritten
run: setup
	$(BIN)/holoforce run paper_two_link --force $(RUN_ARGS)

## test: the whole suite (unit, validation, Dask and browser tests), as CI runs it
# (the install and the browser's check or apt install at once: neither needs the other)
test:
	@$(MAKE) --no-print-directory -j2 setup-test chromium
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadfile $(PYTEST_ARGS)

setup: $(VENV)/.installed-run
setup-test: $(VENV)/.installed-test

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	# setuptools and wheel: `pip wheel --no-build-isolation .` in this venv (bdist_wheel)
	$(BIN)/python -m pip install --quiet --upgrade pip setuptools wheel

# The install in two halves at once: pip installs the project (editable) with its dependencies
# but without the compiled core (HOLOFORCE_NO_CORE; pip is one process, unpacking, byte-compiling
# and writing files), while setup.py builds the core in place beside it (one compiler per core,
# or the build cache when nothing it depends on changed), which pip's build would otherwise do
# first, alone. Both need only the build-system requirements, installed first; the recipe fails
# if either half fails (a core that cannot be built is a warning and the Python path, as before).
define install
	$(BIN)/python -m pip install --quiet $(BUILD_REQUIRES)
	HOLOFORCE_NO_CORE=1 $(BIN)/python -m pip install --quiet --no-build-isolation -e "$(1)" & \
	pip=$$!; $(BIN)/python setup.py --quiet build_ext --inplace; core=$$?; \
	wait $$pip && exit $$core
endef

$(VENV)/.installed-run: $(PACKAGING) | $(BIN)/python
	$(call install,.)
	touch $@

# The test extras include everything `make run` needs: its stamp is renewed too.
$(VENV)/.installed-test: $(PACKAGING) | $(BIN)/python
	$(call install,.[test$(comma)dask])
	touch $@ $(VENV)/.installed-run

# Debian's chromium for the browser tests: installed when missing and we are root with apt,
# else one line says what to run (the browser tests skip with that line as their reason).
chromium:
	@$(PYTHON) tests/browser/chromium_setup.py
