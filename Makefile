# Handover Studio. `make run` and `make test` set everything up on a fresh machine.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
FULL   := $(VENV)/.installed-full-stamp

.PHONY: install run test bench objects clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

# the test suite and the benchmarks also need the URDF robots (pip extra "robots")
$(FULL): $(STAMP)
	$(BIN)/python -m pip install -q -e '.[test,robots]'
	touch $(FULL)

install: $(STAMP)

run: $(STAMP)
	$(BIN)/hstudio grasps mug

test: $(FULL)
	$(BIN)/python -m pytest -q -n 2

bench: $(FULL)
	$(BIN)/python bench/grasps.py
	$(BIN)/python bench/ik.py

objects: $(STAMP)
	$(BIN)/python objects/generate.py

clean:
	rm -rf $(VENV) .pytest_cache artifacts
