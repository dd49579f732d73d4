# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # A study: where does the paper's Example 1 stay certifiable?
#
# `lmisafe study` runs problems × a grid of overrides × methods, each task a verified design
# (or a checked proof of infeasibility), and writes a journal, tables and certificates. Here:
# Example 1 over the initial level h and the first actuator's limit μ0(1), the paper's
# formulation against the exact one, in one process (`--workers 0`; without it a local Dask
# cluster runs the tasks).

# %%
import csv
import shutil
import subprocess
import sys
from pathlib import Path

import matplotlib.pyplot as plt

from lmisafe.model.bundled import examples_dir

shutil.rmtree("grid", ignore_errors=True)  # a fresh run (a study refuses a used folder)
study = Path("example1-grid.yaml")
study.write_text(
    f"""name: example1-grid
problems: ["{(examples_dir() / "example1.yaml").as_posix()}"]
grid:
  initial.h: [0.2, 0.4, 0.6, 0.7, 0.8]
  saturation.u_max[0]: [0.1, 0.2, 0.3, 0.6]
methods:
  - {{label: paper, formulation: paper}}
  - {{label: exact, formulation: exact}}
"""
)
run = subprocess.run(
    [
        sys.executable,
        "-m",
        "lmisafe",
        "study",
        str(study),
        "--workers",
        "0",
        "--out",
        "grid",
        "--no-figures",
        "--quiet",
    ],
    capture_output=True,
    text=True,
)
print(run.stderr[-2000:])
assert run.returncode == 0
rows = list(csv.DictReader(Path("grid/results.csv").read_text().splitlines()))
print(len(rows), "tasks:", sorted({r["status"] for r in rows}))

# %% [markdown]
# Every feasible row has its certificate in `grid/certs/`, re-checkable with
# `lmisafe verify`; the summary is in `grid/summary.md`.

# %%
print(Path("grid/summary.md").read_text()[:1500])

# %% [markdown]
# The feasibility map of each variant: a filled marker is a verified certificate, a cross a
# proof of infeasibility.

# %%
fig, axes = plt.subplots(1, 2, figsize=(9, 3.8), sharey=True)
for ax, variant in zip(axes, ("paper", "exact"), strict=True):
    for r in (r for r in rows if r["variant"] == variant):
        h, u = float(r["initial.h"]), float(r["saturation.u_max[0]"])
        ok = r["status"] == "feasible"
        ax.plot(h, u, "o" if ok else "x", color="tab:green" if ok else "tab:red", ms=9)
    ax.set_title(f"Example 1, {variant} formulation")
    ax.set_xlabel("initial level h")
axes[0].set_ylabel("mu_0(1)")
plt.tight_layout()
plt.show()
