# Entry points for a fresh machine: `make reproduce` (main job) and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: reproduce simulate demo test bench clean clean-cache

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
	$(BIN)/python -m pytest -q --durations=20

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

clean-cache:  # never needed after an edit (the cache is keyed by the compiled sources)
	rm -rf "$${HOTCOLD_CACHE_DIR:-$${XDG_CACHE_HOME:-$$HOME/.cache}/hotcold}"
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete

clean: clean-cache
	rm -rf $(VENV) build src/*.egg-info
