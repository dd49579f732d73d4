# The two set-up commands: `make run` (the main job on a bundled example) and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint format bench bench-large figures clean compare-table dt-table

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

# Issue 21: ipm, QICS and Clarabel on large programs up to 64 x 16 x 2, time to a verified
# certificate or to a verdict (a 300 s budget per design), ratios to `import cvxpy`; takes
# about an hour on two cores.
bench-large: $(STAMP)
	$(BIN)/python bench/bench_large.py --sizes 16x16,32x16,48x16,64x16 --nu 2 --solvers default,ipm,qics,clarabel --limit 300 --out bench/large-feasible.md
	$(BIN)/python bench/bench_large.py --sizes 16x16,32x16,48x16,64x16 --nu 2 --solvers default,ipm,qics,clarabel --limit 300 --infeasible --out bench/large-infeasible.md

# Regenerate the README's `lmisafe compare` table for the bundled examples.
compare-table: $(STAMP)
	$(BIN)/python bench/readme_compare.py

# Regenerate the README's discrete-time table (issue 18: ZOH of Examples 1 and 2, largest h).
dt-table: $(STAMP)
	$(BIN)/python bench/dt_table.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache example2.cert.json

# The paper's Figures 1-5 for the bundled examples (certificates in a scratch directory).
FIG := docs/figures
FIGTMP := $(FIG)/.certs
figures: $(STAMP)
	mkdir -p $(FIGTMP)
	$(BIN)/lmisafe design problems/example1.yaml -q --objective feasibility --out $(FIGTMP)/ex1-feas.json
	$(BIN)/lmisafe design problems/example1.yaml -q --out $(FIGTMP)/ex1-opt.json
	$(BIN)/lmisafe design problems/example1.yaml -q --set initial.h=0.68 --out $(FIGTMP)/ex1-h068.json
	$(BIN)/lmisafe design problems/example2.yaml -q --objective feasibility --out $(FIGTMP)/ex2-feas.json
	$(BIN)/lmisafe design problems/example2.yaml -q --out $(FIGTMP)/ex2-opt.json
	$(BIN)/lmisafe plot $(FIGTMP)/ex1-feas.json $(FIGTMP)/ex1-opt.json -o $(FIG)/fig1-example1-overlay.png \
	  --title "Fig. 1 - Example 1: B (Theorem 4, feasibility) vs B_Opt (OP2), h = 0.16"
	$(BIN)/lmisafe plot $(FIGTMP)/ex1-opt.json -o $(FIG)/fig2-example1-h016.png --trajectories 20 \
	  --title "Fig. 2 - Example 1, OP2, h = 0.16: trajectories from the boundary of B"
	$(BIN)/lmisafe plot $(FIGTMP)/ex1-h068.json -o $(FIG)/fig3-example1-h068.png --trajectories 20 \
	  --title "Fig. 3 - Example 1, OP2, h = 0.68: trajectories from the boundary of B"
	$(BIN)/lmisafe plot $(FIGTMP)/ex2-feas.json $(FIGTMP)/ex2-opt.json -o $(FIG)/fig4-example2-overlay.png \
	  --title "Fig. 4 - Example 2 (8 vertices): B (Theorem 4, feasibility) vs B_Opt (OP2)"
	$(BIN)/lmisafe plot $(FIGTMP)/ex2-opt.json -o $(FIG)/fig5-example2.png --trajectories 20 \
	  --title "Fig. 5 - Example 2, OP2: 20 trajectories from the boundary of B (random α)"
	for c in $(FIGTMP)/*.json; do $(BIN)/lmisafe simulate $$c -q || exit 1; done
	rm -rf $(FIGTMP)
