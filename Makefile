# passive3d — every target sets itself up in a local .venv.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# the lower bounds of pyproject.toml, in a venv of their own (make lower-bounds)
LOWER  := .venv-lower
# a fast subset of the suite that needs only the runtime dependencies and the test and scenes extras
FAST_TESTS := tests/test_units.py tests/test_io.py tests/test_brdf.py tests/test_metrics.py \
              tests/test_claim1.py tests/test_feasibility.py tests/test_designfile.py tests/test_slm.py \
              tests/test_slm_cli.py tests/test_scene_cli.py tests/test_cli_errors.py tests/test_render_fast.py \
              tests/test_jit_cache.py tests/test_slm_handoff.py
export MPLBACKEND := Agg

.PHONY: demo test test-full lint install bench clean browser lock lower-bounds readme-check test-slmsuite

# the exact versions of constraints.txt (CI's lock); pyproject.toml only bounds them
$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -c constraints.txt -e '.[all]'
	touch $(STAMP)

install: $(STAMP)

# compile and cache every kernel the commands use first (passive3d warm: small inputs, 80 s
# of CPU once on a shared machine, seconds when the cache is fresh), so the first render after make demo runs warm
demo: $(STAMP)
	$(VENV)/bin/passive3d warm
	$(VENV)/bin/passive3d demo -o out/demo

browser:
	bash scripts/install-browser.sh

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks

test: $(STAMP) browser lint
	$(PY) -m pytest -q -n 2 tests

# make test with every fuzz example of the design-file fuzzers (150 each, not 50); longer, not part of CI
test-full: $(STAMP) browser lint
	PASSIVE3D_FULL_TRIALS=1 $(PY) -m pytest -q -n 2 tests

# rewrite the lock from the current .venv (after upgrading it and seeing make test pass)
lock: $(STAMP)
	$(PY) scripts/deps.py lock > constraints.txt.new && mv constraints.txt.new constraints.txt

# install every lower bound of pyproject.toml into $(LOWER) and run the fast subset there
lower-bounds: $(STAMP)
	rm -rf $(LOWER)
	$(PYTHON) -m venv $(LOWER)
	$(PY) scripts/deps.py lower > $(LOWER)/lower-bounds.txt
	$(LOWER)/bin/python -m pip install -q --upgrade pip
	$(LOWER)/bin/python -m pip install -q -c $(LOWER)/lower-bounds.txt -e '.[test,scenes]'
	$(LOWER)/bin/python -m pip freeze --exclude-editable > $(LOWER)/installed.txt
	NUMBA_CACHE_DIR=$(LOWER)/kernel-cache $(LOWER)/bin/python -m pytest -q -p no:cacheprovider $(FAST_TESTS)

# the SLM hand-off against slmsuite's simulated SLM (the slmsuite extra: about 300 MB more, with opencv)
test-slmsuite: $(STAMP)
	$(PY) -m pip install -q -c constraints.txt -e '.[slmsuite]'
	$(PY) -m pytest -q tests/test_slm_handoff.py

# paste the README's CLI quick-start into a temporary folder, twice (first run, warm); several minutes
readme-check: $(STAMP)
	bash scripts/readme-check.sh --passes 2

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) $(LOWER) out .pytest_cache
