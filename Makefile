# beamtrack — the two commands a new user types are `make reproduce` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
RESULTS ?= results

.PHONY: setup reproduce test test-slow test-all bench lint docs clean lock

setup: $(STAMP)

$(STAMP): requirements.lock pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet --require-hashes -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps -e .
	@touch $(STAMP)

reproduce: setup
	$(BIN)/beamtrack --results $(RESULTS) reproduce
	$(BIN)/beamtrack --results $(RESULTS) check-reference

# Both cores; numba's kernels are compiled once, before the workers start (tests/conftest.py);
# the 15 slowest tests are listed at the end. The few end-to-end runs marked `slow` (killed and
# resumed processes, executor equivalence, first compilations of user-written modes) are left
# to `make test-slow`, and the summary says how many; CI (.ci/run) runs both.
test: setup
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup --durations=15 -m "not slow"

test-slow: setup
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup --durations=15 -m slow

test-all: setup
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup --durations=15

bench: setup
	@mkdir -p $(RESULTS)
	$(BIN)/python -m pytest -q -s tests/bench -o python_files='bench_*.py' \
		--benchmark-json=$(RESULTS)/bench.json

# The documentation site (mkdocs, Material theme; configured in docs/config/) in build/site/: the results pages from the newest
# results first, the README's figure from the newest report, then a strict build (a broken
# link, a missing page or a bad reference fails it).
docs: setup
	$(BIN)/beamtrack --results $(RESULTS) report --docs docs/results
	$(BIN)/python docs/config/readme_figure.py $(RESULTS)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict -f docs/config/mkdocs.yml

lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

# Regenerate the lock file (needs uv: `pip install uv`).
lock:
	uv pip compile pyproject.toml --extra dev --extra dask --extra docs --python-version 3.11 --generate-hashes -o requirements.lock

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .hypothesis build *.egg-info site docs/results
	find $(RESULTS) -mindepth 1 -maxdepth 1 ! -name README.md ! -name reference -exec rm -rf {} +
