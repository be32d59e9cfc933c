# Handover Studio. `make run` and `make test` set everything up on a fresh machine.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
FULL   := $(VENV)/.installed-full-stamp

.PHONY: install run api test test-fast check bench objects chromium clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

# the test suite and the benchmarks also need the URDF robots (pip extra "robots") and the YCB scans ("ycb")
$(FULL): $(STAMP)
	$(BIN)/python -m pip install -q -e '.[test,robots,ycb]'
	touch $(FULL)

install: $(STAMP)

# the 3D studio (http://127.0.0.1:8080) and the REST API with the web pages (http://127.0.0.1:8000);
# make run PORT=8090 API_PORT=8010 WORKSPACE=my_ws picks other ports and a workspace
SERVE_ARGS = $(if $(PORT),--port $(PORT)) $(if $(API_PORT),--api-port $(API_PORT))
WS_ARG = $(if $(WORKSPACE),--workspace $(WORKSPACE))
run: $(STAMP)
	$(BIN)/hstudio $(WS_ARG) serve $(SERVE_ARGS)

api: $(STAMP)
	$(BIN)/hstudio $(WS_ARG) api $(if $(API_PORT),--port $(API_PORT))

# the browser tests drive Debian's Chromium with playwright (playwright's own browser download is never used)
chromium:
	@test -x /usr/bin/chromium || command -v chromium >/dev/null || { \
	  echo "installing Debian's chromium for the browser tests"; \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null || \
	  { apt-get update -q >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium >/dev/null; } || \
	  { echo "could not install chromium: run 'apt-get install -y chromium' as root"; exit 1; }; }

# lint and type-check (configured in pyproject.toml: [tool.ruff], [tool.mypy])
check: $(STAMP)
	$(BIN)/python -m ruff check studio tests bench
	$(BIN)/python -m mypy

test: $(FULL) chromium check
	$(BIN)/python -m pytest -q -n 2

# the quick loop: the suite without the tests marked slow (browsers, real servers, batches, fuzzers, YCB)
test-fast: $(FULL)
	$(BIN)/python -m pytest -q -n 2 -m "not slow"

bench: $(FULL)
	$(BIN)/python bench/grasps.py
	$(BIN)/python bench/ik.py
	$(BIN)/python bench/plan.py
	$(BIN)/python bench/real.py
	$(BIN)/python bench/upright.py
	$(BIN)/python bench/api.py
	$(BIN)/python bench/robots.py
	$(BIN)/python bench/suggest.py
	$(BIN)/python bench/first_render.py
	$(BIN)/python bench/reliability.py
	$(BIN)/python bench/batch.py

objects: $(STAMP)
	$(BIN)/python objects/generate.py

clean:
	rm -rf $(VENV) .pytest_cache artifacts hstudio-data
