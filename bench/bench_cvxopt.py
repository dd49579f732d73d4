"""CVXOPT (cvxpy's CVXOPT interface) on the scaling grid's problems: why lmisafe has its own ipm.

CVXOPT's conelp is the classical Schur-complement interior-point method a library could have
given us; it is not a dependency (GPL, and slower here).  Measure it next to ipm with a
throw-away install:

    .venv/bin/pip install --target /tmp/cvxopt_pkg cvxopt
    PYTHONPATH=/tmp/cvxopt_pkg .venv/bin/python bench/bench_cvxopt.py 32 16
    .venv/bin/python bench/bench_suite.py --cell 32 16 1 ipm

Prints the status, the wall time of compile + solve (the certificate is not built or
checked, so this is a lower bound on a design with CVXOPT) and the objective.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _problems import rand_problem


def main() -> int:
    import cvxpy as cp

    import lmisafe
    from lmisafe.studies.pipeline import build_formulation

    if "CVXOPT" not in cp.installed_solvers():
        print("cvxopt is not installed (see the module docstring)", file=sys.stderr)
        return 2
    n, N = int(sys.argv[1]), int(sys.argv[2])
    prob = build_formulation(lmisafe.problem_from_dict(rand_problem(n, N, 1))).cvx_problem()
    t = time.perf_counter()
    prob.solve(solver=cp.CVXOPT)
    print(f"cvxopt {n}/{N}/1: {prob.status}, {time.perf_counter() - t:.2f} s, value {prob.value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
