# Entry points for a fresh machine: `make reproduce` (main job) and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: reproduce simulate demo test test-fast bench clean clean-cache

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,iot]'
	touch $(STAMP)

reproduce: $(STAMP)
	$(BIN)/hotcold reproduce --out out/reproduce

simulate: $(STAMP)
	$(BIN)/hotcold simulate

demo: $(STAMP)
	$(BIN)/hotcold demo

test: $(STAMP)
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/python -m pytest -q --durations=20 -n 2 --dist loadgroup

# the unit tests, without the subprocess, Dask, browser, fuzz, reproduce and slow ones
# (markers: tests/conftest.py), on two pytest-xdist workers as make test. Measured on
# 2026-12-22 with a warm compile cache on the 2-core development machine: 36 s and 38 s wall,
# ruff included, 1,233 tests (55 s to 2.5 min in the first run after an edit to the shared
# compiled code, which compiles it again; on one worker, the day before: 1 min 50 s)
test-fast: $(STAMP)
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup \
		-m "not (subprocess or dask or browser or fuzz or reproduce or slow)"

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

clean-cache:  # never needed after an edit (the cache is keyed by the compiled sources)
	rm -rf "$${HOTCOLD_CACHE_DIR:-$${XDG_CACHE_HOME:-$$HOME/.cache}/hotcold}"
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete

clean: clean-cache
	rm -rf $(VENV) build src/*.egg-info
