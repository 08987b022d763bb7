# Every target builds its own virtualenv with python3.12 (see .python-version).
PYTHON ?= python3.12
VENV ?= .venv
BIN := $(VENV)/bin
export HF_HUB_OFFLINE ?= 1

.PHONY: install demo test test-all clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

install: $(BIN)/python
	$(BIN)/pip install -e '.[test]'

demo: install
	$(BIN)/plato-demo

test: install
	$(BIN)/python -m pytest -m "not slow" tests

test-all: install
	$(BIN)/python -m pytest tests

clean:
	rm -rf $(VENV) outputs
