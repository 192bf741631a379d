# Two entry points; both create .venv on first use and install the package into it.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
STAMP_DEV := $(VENV)/.installed-dev

.PHONY: report test lint schema wheel docs clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

# The distribution was called `workbench` before it became `ilc-workbench`: an old .venv drops that
# record first, so that one distribution owns the package.
$(STAMP): pyproject.toml setup.py | $(PY)
	$(PY) -m pip uninstall --quiet --yes workbench 2>/dev/null || true
	$(PY) -m pip install --quiet -e .
	touch $@

$(STAMP_DEV): pyproject.toml setup.py | $(PY)
	$(PY) -m pip uninstall --quiet --yes workbench 2>/dev/null || true
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $@ $(STAMP)

## make report: build every design report into reports/out/
report: $(STAMP)
	$(PY) -m reports.build_all

## make test: the default test suite (slow studies excluded)
test: $(STAMP_DEV)
	$(PY) -m pytest -m "not slow" -q

lint: $(STAMP_DEV)
	$(VENV)/bin/ruff check workbench tests reports benchmarks

## make schema: regenerate problems/schema.json and the design-kinds table of problems/README.md
## from the operator registry (after adding a law or changing a constructor's type hints)
schema: $(STAMP)
	$(PY) -m workbench schema --write

## make wheel: the wheel (with the problem files) into dist/
wheel: $(STAMP_DEV)
	rm -rf build  # a stale build/lib would put deleted modules in the wheel
	$(PY) -m pip wheel . --no-deps --no-build-isolation -w dist

## make docs: the documentation site (Sphinx, executed gallery) into docs/_build/html, warnings as errors
docs: $(STAMP_DEV)
	$(PY) -m sphinx -W --keep-going -b html docs docs/_build/html

clean:
	rm -rf reports/out docs/_build docs/auto_examples docs/api/generated docs/sg_execution_times.rst .pytest_cache build dist
