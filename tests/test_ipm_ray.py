"""ipm's own Farkas ray (issue 21): an ``infeasible`` from ipm comes with its dual iterate,
which the refuter proposes to the independent check before asking Clarabel and SCS (at 48-64
states their feasibility solves take minutes).  The check decides, not ipm: a ray that does
not prove anything is passed over."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import lmisafe
from lmisafe.solving.farkas import ray_proposals, rows_to_duals
from lmisafe.studies.pipeline import build_formulation

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def rows_of(c: object) -> int:
    """How many compiled rows a constraint takes: its entries (orthant) or its svec (PSD)."""
    shape = getattr(c, "shape", ())
    if type(c).__name__ == "PSD":
        return shape[0] * (shape[0] + 1) // 2
    return int(np.prod(shape)) if shape else 1


def test_ipm_ray_proves_example1_beyond_its_boundary() -> None:
    """Example 1 at h = 0.8 (past 0.6926) with ipm alone: infeasible, proved by ipm's own dual
    iterate, and the infeasibility certificate verifies."""
    prob = lmisafe.load_problem(
        PROBLEMS / "example1.yaml",
        overrides=["initial.h=0.8", "solver.name=ipm", "solver.fallback=false"],
    )
    res = lmisafe.design(prob)
    assert res.status == "infeasible"
    assert "Farkas ray from ipm's own: proved" in res.attempts[0].message
    assert "clarabel" not in res.attempts[0].message
    assert res.infeasibility is not None
    assert lmisafe.verify_certificate(res.infeasibility).valid


def test_rows_to_duals_positions_and_scaling() -> None:
    """The rows map onto the constraints in cvxpy's stuffing order (orthant rows of the
    inequalities in order, then each PSD cone's upper triangle column by column), a PSD
    block to a symmetric matrix with the off-diagonal entries divided by sqrt 2; a vector of
    the wrong length maps to None."""
    prob = lmisafe.load_problem(PROBLEMS / "example2.yaml")
    form = build_formulation(prob)
    cons = form.constraints
    lin = [c for c in cons if type(c).__name__ != "PSD"]
    psd = [c for c in cons if type(c).__name__ == "PSD"]
    total = sum(rows_of(c) for c in cons)
    rows = np.arange(1.0, total + 1)
    duals = rows_to_duals(cons, rows)
    assert duals is not None
    by_id = {id(c): Z for c, Z in zip(cons, duals, strict=True)}
    off = 0
    for c in lin:
        k = rows_of(c)
        assert np.array_equal(np.ravel(by_id[id(c)], order="F"), rows[off : off + k])
        off += k
    for c in psd:
        n = c.shape[0]
        Z = by_id[id(c)]
        assert np.array_equal(Z, Z.T)
        for j in range(n):  # upper triangle, column by column
            for i in range(j + 1):
                want = rows[off] if i == j else rows[off] / np.sqrt(2.0)
                assert Z[i, j] == pytest.approx(want, rel=1e-15)
                off += 1
    assert off == total
    assert rows_to_duals(cons, rows[:-1]) is None


def test_a_ray_that_proves_nothing_is_passed_over() -> None:
    """ipm's own ray, spoiled (one LMI's dual scaled by 10: c_0 < 0 still, but A'z != 0),
    is proposed, does not prove, and Clarabel's comes next and proves."""
    from lmisafe.checking.infeasibility import prove
    from lmisafe.methods.operator import formulation_program

    prob = lmisafe.load_problem(
        PROBLEMS / "example1.yaml",
        overrides=["initial.h=0.8", "solver.name=ipm", "solver.fallback=false"],
    )
    res = lmisafe.design(prob)
    ray = res.attempts[0].ray
    assert res.status == "infeasible" and ray is not None
    form = build_formulation(prob)
    program = formulation_program(form, False)
    good = [(w, prove(program, d, False, "").proved) for w, d in ray_proposals(form, False, ray)]
    assert good[0] == ("own", True)
    bad = np.array(ray, dtype=float)
    n_lin = sum(rows_of(c) for c in form.constraints if type(c).__name__ != "PSD")
    first = next(c for c in form.constraints if type(c).__name__ == "PSD")
    k = rows_of(first)
    bad[n_lin : n_lin + k] *= 10.0
    seen = []
    for who, duals in ray_proposals(form, False, bad):
        seen.append((who, prove(program, duals, False, "").proved))
        if seen[-1][1]:
            break
    assert seen == [("own", False), ("clarabel", True)]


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
