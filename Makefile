# Two commands are the contract: `make run` and `make test` (see README.md).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: run test bench figures clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e '.[test,plots]'
	$(BIN)/python -m compileall -q src/esail  # bytecode, as pip writes it for a wheel install
	touch $(STAMP)

run: $(STAMP)
	mkdir -p results
	$(BIN)/esail transfer earth mars --depart 2029-02-01 --ac 1 --out results/earth-mars

test: $(STAMP)  # one pytest worker per CPU; a file's tests stay on one worker (module fixtures once)
	$(BIN)/python -m pytest -n auto --dist loadfile

bench: $(STAMP)
	$(BIN)/python bench/transfers.py

figures: $(STAMP)  # docs/figures/*.png, shown by docs/figures.md
	$(BIN)/python docs/make_figures.py

clean:
	rm -rf $(VENV) results .pytest_cache .hypothesis
