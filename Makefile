# Two entry points; both create .venv on first use and install the package into it.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
STAMP_DEV := $(VENV)/.installed-dev

.PHONY: report test lint clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install --quiet -e .
	touch $@

$(STAMP_DEV): pyproject.toml | $(PY)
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

clean:
	rm -rf reports/out .pytest_cache
