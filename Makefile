# Each target sets up .venv itself on a fresh machine (Python 3.10+, packages from PyPI).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
INSTALLED := $(VENV)/.installed

.PHONY: test demo bench graph clean

$(INSTALLED): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test]"
	touch $(INSTALLED)

demo: $(INSTALLED)
	$(VENV)/bin/drake-srs simulate --scenario fig7_from_right --out out/demo

# The test files in two processes, one per core; a file's tests stay in one, sharing its long runs
# (tests/conftest.py), but for the groups a file makes itself (test_diagram.py's two halves).
test: $(INSTALLED)
	$(PY) -m pytest -q -n 2 --dist loadgroup

graph: $(INSTALLED)
	$(VENV)/bin/drake-srs graph --out diagrams/system.svg

bench: $(INSTALLED)
	$(VENV)/bin/drake-srs bench --out bench/results

clean:
	rm -rf $(VENV) out bench/results .pytest_cache .hypothesis
