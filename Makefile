# The two set-up commands: `make run` (the main job on a bundled example) and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint format bench figures clean compare-table

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/lmisafe design problems/example2.yaml --out example2.cert.json
	$(BIN)/lmisafe verify example2.cert.json --exact --quiet && echo "example2.cert.json: verified exactly"

test: $(STAMP)
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check lmisafe tests bench
	$(BIN)/ruff format --check lmisafe tests bench
	$(BIN)/mypy lmisafe

format: $(STAMP)
	$(BIN)/ruff format lmisafe tests bench
	$(BIN)/ruff check --fix lmisafe tests bench

# The benchmark suite of issue 9 at a size that finishes in a few minutes (tables on stdout
# and in bench/results.md; the curated before/after tables are in docs/benchmarks.md).
bench: $(STAMP)
	$(BIN)/python bench/bench_suite.py --grid quick --limit 20 --rounds 5 --out bench/results.md

# Regenerate the README's `lmisafe compare` table for the bundled examples.
compare-table: $(STAMP)
	$(BIN)/python bench/readme_compare.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache example2.cert.json
