"""ipm's own Farkas ray (issue 21): an ``infeasible`` from ipm comes with its dual iterate,
which the refuter proposes to the independent check before asking Clarabel and SCS (at 48-64
states their feasibility solves take minutes).  The check decides, not ipm: a ray that does
not prove anything is passed over."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import lmisafe
from lmisafe.solving.farkas import ray_proposals, rows_to_duals
from lmisafe.studies.pipeline import build_formulation

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def test_ipm_ray_proves_example1_beyond_its_boundary() -> None:
    """Example 1 at h = 0.8 (past 0.6926) with ipm alone: infeasible, proved by ipm's own dual
    iterate, and the infeasibility certificate verifies."""
    prob = lmisafe.load_problem(
        PROBLEMS / "example1.yaml",
        overrides=["initial.h=0.8", "solver.name=ipm", "solver.fallback=false"],
    )
    res = lmisafe.design(prob)
    assert res.status == "infeasible"
    assert "Farkas ray from the solver's own dual iterate: proved" in res.attempts[0].message
    assert "clarabel" not in res.attempts[0].message
    assert res.infeasibility is not None
    assert lmisafe.verify_certificate(res.infeasibility).valid


def test_rows_to_duals_shapes_and_mismatch() -> None:
    """The rows map onto the constraints (orthant rows in order, PSD svec to a symmetric
    matrix with off-diagonals / sqrt 2); a vector of the wrong length maps to None."""
    prob = lmisafe.load_problem(PROBLEMS / "example2.yaml")
    form = build_formulation(prob)
    cons = form.constraints
    sizes = []
    for c in cons:
        n = c.shape[0] if c.shape else 1
        sizes.append(n * (n + 1) // 2 if type(c).__name__ == "PSD" else int(np.prod(c.shape)))
    rows = np.arange(1.0, sum(sizes) + 1)
    duals = rows_to_duals(cons, rows)
    assert duals is not None
    for c, Z in zip(cons, duals, strict=True):
        if type(c).__name__ == "PSD":
            assert Z.shape == c.shape and np.array_equal(Z, Z.T)
    assert rows_to_duals(cons, rows[:-1]) is None


def test_a_ray_that_proves_nothing_is_passed_over() -> None:
    """A proposed ray that is not a Farkas certificate (the all-ones vector) is not yielded
    as the solver's own, or does not prove: the next proposal (Clarabel's) comes next."""
    prob = lmisafe.load_problem(PROBLEMS / "example1.yaml", overrides=["initial.h=0.8"])
    form = build_formulation(prob)
    cons = form.constraints
    total = 0
    for c in cons:
        n = c.shape[0] if c.shape else 1
        total += n * (n + 1) // 2 if type(c).__name__ == "PSD" else int(np.prod(c.shape))
    from lmisafe.checking.infeasibility import prove
    from lmisafe.methods.operator import formulation_program

    program = formulation_program(form, False)
    seen = []
    for who, duals in ray_proposals(form, False, np.ones(total)):
        seen.append((who, prove(program, duals, False, "").proved))
        if seen[-1][1]:
            break
    assert seen[-1] == ("clarabel", True)
    assert all(not ok for who, ok in seen[:-1])


def test_no_solver_rays_at_large_sizes() -> None:
    """At n_x >= RAY_SOLVERS_BELOW_NX only the solver's own ray is proposed: without one the
    refuter proves nothing and says why (Clarabel's feasibility solve takes minutes and
    GiBs there), so the verdict stays undecided instead of a machine out of memory."""
    from lmisafe.solving.policy import Attempt
    from lmisafe.studies.refute import RAY_SOLVERS_BELOW_NX, refuter

    prob = lmisafe.load_problem(PROBLEMS / "example1.yaml", overrides=["initial.h=0.8"])
    form = build_formulation(prob)
    att = Attempt("ipm", False, "infeasible")
    assert refuter(form, RAY_SOLVERS_BELOW_NX)(att) is None
    assert "not asked for a ray" in att.message
    small = Attempt("ipm", False, "infeasible")
    ev = refuter(form, prob.n_x)(small)
    assert ev is not None and ev.proved and "clarabel: proved" in small.message
