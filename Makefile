# One command to set up and simulate, one to test. Everything installs into .venv on first use.
VENV ?= .venv
PYTHON ?= python3
PRESET ?= prototype
OUT ?= out/$(PRESET)

.PHONY: run test bench clean

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -e '.[test]'
	touch $@

run: $(VENV)/.installed
	$(VENV)/bin/rtns simulate --preset $(PRESET) --out $(OUT)

test: $(VENV)/.installed
	$(VENV)/bin/python -m pytest -n auto

bench: $(VENV)/.installed
	$(VENV)/bin/python benchmarks/flight_cost.py

clean:
	rm -rf out
