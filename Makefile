# Set-up and the two everyday commands. `make run` and `make test` create the
# virtual environment on first use, with a Python >= 3.12 found on their own.
VENV ?= .venv
PYTHON := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test lint clean

run: $(STAMP)
	$(VENV)/bin/igrip run $(ARGS)

test: $(STAMP)
	PYTHONWARNINGS=error DRAKE_DEPRECATION_RUNTIME_SEVERITY=error $(PYTHON) -m pytest $(ARGS)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

$(STAMP): pyproject.toml
	@test -x $(PYTHON) || $$(scripts/find-python) -m venv $(VENV)
	$(PYTHON) -m pip install --quiet --upgrade pip
	$(PYTHON) -m pip install --quiet -e '.[test]'
	@touch $(STAMP)

clean:
	rm -rf $(VENV)
