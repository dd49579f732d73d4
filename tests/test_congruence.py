"""ipm's structured Schur complement (issue 21): congruence terms read from the cvxpy
expressions (:mod:`lmisafe.solving.structure`) and the Schur blocks they give
(:mod:`lmisafe.solving.congruence`).

The reference is ipm's dense Gram matrix of the same data: at random scalings both must
agree to rounding, terms that do not reproduce a cone's data must be refused (that cone
then takes the dense path), and the solver must take the same iterates either way.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cvxpy as cp
import numpy as np
import pytest
import scipy.sparse as sp

import lmisafe
from lmisafe.methods import get_method
from lmisafe.methods.terms import terms_matrix
from lmisafe.solving import ipm
from lmisafe.solving.congruence import CongruenceSchur, check_terms
from lmisafe.solving.settings import SolverSettings
from lmisafe.solving.structure import lmi_terms
from lmisafe.studies.generate import rand_problem

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def compiled(problem: Any) -> tuple[Any, dict[str, Any], list[Any]]:
    """The formulation's cvxpy Problem compiled for Clarabel, and its congruence terms."""
    import cvxpy.settings as s
    from cvxpy.reductions.solvers.conic_solvers.conic_solver import ConicSolver

    f = get_method(problem.method).formulate(problem)
    prob = f.cvx_problem()
    data, chain, inv = prob.get_problem_data(cp.CLARABEL)
    dims = data[ConicSolver.DIMS]
    m = data[s.A].shape[1]
    terms = lmi_terms(prob, chain, inv, inv[-1][chain.solver.VAR_ID], m, len(dims.psd))
    prog = {
        "c": data[s.C],
        "A": sp.csr_array(data[s.A]),
        "b": data[s.B],
        "zero": dims.zero,
        "nonneg": dims.nonneg,
        "psd": list(dims.psd),
    }
    return f, prog, terms


def scaled(prog: dict[str, Any], terms: list[Any] | None) -> Any:
    return ipm._Scaled(
        prog["c"], prog["A"], prog["b"], prog["zero"], prog["nonneg"], prog["psd"], terms
    )


def random_scalings(psd: list[int], seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.standard_normal((k, k)) + 3 * np.eye(k) for k in psd]


@pytest.mark.parametrize(
    ("formulation", "seed"), [("exact", 1), ("paper", 2)], ids=["exact", "paper"]
)
def test_theorem4_every_lmi_structured(formulation: str, seed: int) -> None:
    """Theorem 4's LMIs -- (26) per vertex, (27) per input, the containments -- all come out
    as congruence terms that reproduce the compiled data."""
    d = rand_problem(6, 3, 2, seed)
    d["design"] = {"formulation": formulation}
    _, prog, terms = compiled(lmisafe.problem_from_dict(d))
    assert all(t is not None for t in terms)
    P = scaled(prog, terms)
    assert P.structured == list(range(len(prog["psd"])))
    assert P.dense == []


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_structured_schur_equals_dense(seed: int) -> None:
    """The Schur complement from the terms equals the dense Gram matrix of the same data,
    at random (non-symmetric, well-conditioned) scalings T: relative 1e-12."""
    d = rand_problem(5, 3, 2, seed)
    _, prog, terms = compiled(lmisafe.problem_from_dict(d))
    Ts = random_scalings(prog["psd"], seed)
    d_l = np.random.default_rng(seed).uniform(0.5, 2.0, prog["nonneg"])
    M_dense = scaled(prog, None).schur(d_l, Ts)
    structured = scaled(prog, terms)
    assert structured.dense == []  # every cone through the terms
    M_kron = structured.schur(d_l, Ts)
    assert np.abs(M_kron - M_dense).max() <= 1e-12 * np.abs(M_dense).max()


def test_wrong_terms_are_refused() -> None:
    """A term that does not reproduce its cone (one entry of L changed) is refused: that
    cone takes the dense path and the Schur complement is still the dense one."""
    d = rand_problem(4, 2, 1, 3)
    _, prog, terms = compiled(lmisafe.problem_from_dict(d))
    j = 2  # a vertex LMI (26)
    bad = [list(t) for t in terms]
    L, e, M = bad[j][0]
    L = L.copy()
    L.flat[int(np.argmax(np.abs(L)))] *= 1.0 + 1e-6
    bad[j][0] = (L, e, M)
    P = scaled(prog, bad)
    assert j not in P.structured and j in P.dense
    Ts = random_scalings(prog["psd"], 4)
    d_l = np.ones(prog["nonneg"])
    M_dense = scaled(prog, None).schur(d_l, Ts)
    assert np.abs(P.schur(d_l, Ts) - M_dense).max() <= 1e-12 * np.abs(M_dense).max()


def test_check_terms_sign_and_shape() -> None:
    """check_terms accepts the cone's linear part up to its sign, and refuses terms of the
    wrong order or pointing past the program's columns."""
    rng = np.random.default_rng(0)
    A = rng.standard_normal((3, 3))
    e = np.array([[0, 1, 2], [1, 3, 4], [2, 4, 5]])
    terms = [(A, e, np.eye(3)), (np.eye(3), e, A)]  # A X + X A'
    assert check_terms(terms, lambda x: -terms_matrix(terms, x), 6)
    assert not check_terms(terms, lambda x: 2 * terms_matrix(terms, x), 6)
    assert not check_terms(terms, lambda x: terms_matrix(terms, x), 5)  # column 5 >= m
    assert not check_terms([(A[:2], e, np.eye(3))], lambda x: np.zeros((3, 3)), 6)


def test_congruence_schur_against_definition() -> None:
    """tr(F_p V F_q V) from its definition, F_p = dF/dx_p, for F(x) = A X + X A' + B Y + Y'B'
    with X symmetric (shared columns) and Y a general 3 x 2 block."""
    rng = np.random.default_rng(5)
    A, B = rng.standard_normal((5, 3)), rng.standard_normal((5, 3))
    J = np.zeros((5, 3))
    J[:3] = np.eye(3)
    Jy = np.zeros((5, 2))
    Jy[3:] = np.eye(2)
    ex = np.array([[0, 1, 2], [1, 3, 4], [2, 4, 5]])
    ey = np.arange(6, 12).reshape(3, 2)
    terms = [(A, ex, J), (J, ex, A), (B, ey, Jy), (Jy, ey.T, B)]
    m = 12
    F = [terms_matrix(terms, np.eye(m)[p]) for p in range(m)]
    X = rng.standard_normal((5, 5))
    V = X @ X.T + np.eye(5)
    want = np.array([[np.trace(F[p] @ V @ F[q] @ V) for q in range(m)] for p in range(m)])
    got = np.zeros((m, m))
    CongruenceSchur(m, [terms]).add(got, [V])
    assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max()


def test_unsupported_lmi_has_no_terms() -> None:
    """An LMI the walk does not know (an elementwise product with a matrix) gets None, and
    the others keep their terms."""
    import cvxpy.settings as s
    from cvxpy.reductions.solvers.conic_solvers.conic_solver import ConicSolver

    W = cp.Variable((3, 3), symmetric=True)
    C = np.arange(9.0).reshape(3, 3) + 1
    prob = cp.Problem(cp.Minimize(cp.trace(W)), [W >> np.eye(3), cp.multiply(C + C.T, W) >> 0])
    data, chain, inv = prob.get_problem_data(cp.CLARABEL)
    dims = data[ConicSolver.DIMS]
    terms = lmi_terms(
        prob, chain, inv, inv[-1][chain.solver.VAR_ID], data[s.A].shape[1], len(dims.psd)
    )
    assert terms[0] is not None and terms[1] is None


def _design(path: Path, structure: bool) -> Any:
    problem = lmisafe.load_problem(path, overrides=["solver.name=ipm", "solver.fallback=false"])
    settings = SolverSettings(ipm={"structure": structure})
    return lmisafe.design(problem, settings=settings)


@pytest.mark.parametrize("name", ["example1.yaml", "example2.yaml", "cartpole.yaml"])
def test_design_same_with_and_without_structure(name: str) -> None:
    """Through the pipeline with ``solver.name: ipm``: the same verified verdict and the same
    barrier (relative 1e-6) with the structured and the dense Schur complement."""
    a, b = _design(PROBLEMS / name, True), _design(PROBLEMS / name, False)
    assert a.status == b.status == "feasible"
    assert a.report is not None and a.report.valid
    assert a.certificate is not None and b.certificate is not None
    Pa = np.array(a.certificate["barrier"]["P"])
    Pb = np.array(b.certificate["barrier"]["P"])
    assert np.abs(Pa - Pb).max() <= 1e-6 * np.abs(Pb).max()


@pytest.mark.parametrize(
    ("name", "method"),
    [
        ("example1.yaml", "theorem4"),
        ("example2.yaml", "theorem4"),
        ("example2.yaml", "pd-dilated"),
        ("example2.yaml", "hull-vertex"),
        ("example2.yaml", "pd-sector"),
        ("example1-dt.yaml", "dt-dilated"),
        ("cartpole.yaml", "theorem4"),
    ],
)
def test_affine_program_from_terms_equals_evaluation(name: str, method: str) -> None:
    """The Farkas check's affine operator read from congruence terms equals the reference
    reading (every expression evaluated at every coordinate): constants and coefficients to
    1e-12 relative, for every block (the bounded variant's too)."""
    from lmisafe.methods.operator import affine_program, constraint_names
    from lmisafe.studies.pipeline import build_formulation

    sets = [f"design.method={method}"]
    if method not in ("theorem4", "dt-dilated"):
        sets.append("design.formulation=exact")
    prob = lmisafe.load_problem(PROBLEMS / name, overrides=sets)
    form = build_formulation(prob)
    cons = form.constraints + form.bounded_constraints
    names = constraint_names(form, True)
    from lmisafe.methods import operator

    read: list[bool] = []
    real = operator._from_terms

    def spy(*args: Any) -> Any:
        out = real(*args)
        read.append(out is not None)
        return out

    operator._from_terms = spy  # type: ignore[assignment]
    try:
        fast = affine_program(cons, names)
    finally:
        operator._from_terms = real  # type: ignore[assignment]
    slow = affine_program(cons, names, use_terms=False)
    assert read and all(read)  # every LMI read from its terms
    assert fast.coordinates == slow.coordinates
    for a, b in zip(fast.blocks, slow.blocks, strict=True):
        scale = max(1.0, float(np.abs(b.coefficients).max()))
        assert np.abs(a.constant - b.constant).max() <= 1e-12 * scale
        assert np.abs(a.coefficients - b.coefficients).max() <= 1e-12 * scale


@pytest.mark.parametrize(
    ("name", "method"),
    [
        ("example2.yaml", "pd-dilated"),
        ("example2.yaml", "pd-sector"),
        ("example2.yaml", "hull-vertex"),
        ("example1.yaml", "hull"),
        ("example1-dt.yaml", "dt-dilated-tv"),
        ("example2-analysis.yaml", "theorem4-analysis"),
    ],
)
def test_structured_schur_other_methods(name: str, method: str) -> None:
    """Every method's LMIs are read as terms (all cones structured) and give the dense Schur
    complement, relative 1e-12, at random scalings."""
    sets = [f"design.method={method}"]
    if method not in ("dt-dilated-tv", "theorem4-analysis"):
        sets.append("design.formulation=exact")
    prob = lmisafe.load_problem(PROBLEMS / name, overrides=sets)
    _, prog, terms = compiled(prob)
    P = scaled(prog, terms)
    assert P.dense == []
    Ts = random_scalings(prog["psd"], 7)
    d_l = np.ones(prog["nonneg"])
    M_dense = scaled(prog, None).schur(d_l, Ts)
    assert np.abs(P.schur(d_l, Ts) - M_dense).max() <= 1e-12 * np.abs(M_dense).max()


def test_walk_refuses_what_it_cannot_read() -> None:
    """Reversed slices raise Unsupported (cvxpy normalizes W[::-1] to a stop of -1, which
    numpy reads as "the last"); a scalar variable times a constant matrix of equal entries,
    then sliced, is read right; an LMI the walk refuses is evaluated instead, so the Farkas
    operator is the reference reading either way."""
    from lmisafe.methods.operator import affine_program
    from lmisafe.methods.terms import Unsupported, expression_terms

    W = cp.Variable((3, 3), symmetric=True)
    t = cp.Variable()
    maps = {W.id: np.array([[0, 1, 2], [1, 3, 4], [2, 4, 5]]), t.id: np.array(6)}
    with pytest.raises(Unsupported):
        expression_terms(W[::-1, ::-1] + W, maps)
    e = (t * np.full((2, 2), 3.0))[0:1, 0:2]
    x = np.arange(1.0, 8.0)
    t.value = x[6]
    assert np.allclose(terms_matrix(expression_terms(e, maps), x), e.value)
    con = (1e4 * W + 1e-9 * W[::-1, ::-1]) >> 0
    fast = affine_program([con], ["a"])
    slow = affine_program([con], ["a"], use_terms=False)
    assert np.array_equal(fast.blocks[0].coefficients, slow.blocks[0].coefficients)


def test_operator_refuses_a_small_wrong_coefficient(monkeypatch: pytest.MonkeyPatch) -> None:
    """Terms with one coefficient off by 1e-9 next to entries of 1e4 (the reviewer's case):
    the entrywise check refuses them and the LMI is evaluated instead."""
    from lmisafe.methods import operator, terms

    W = cp.Variable((3, 3), symmetric=True)
    con = (1e4 * W) >> 0
    real = terms.expression_terms

    def spoiled(e: Any, maps: Any) -> Any:
        out = real(e, maps)
        L, em, M = out[0]
        L = L.copy()
        L[2, 2] += 1e-9
        return [(L, em, M), *out[1:]]

    monkeypatch.setattr(terms, "expression_terms", spoiled)
    fast = operator.affine_program([con], ["a"])
    slow = operator.affine_program([con], ["a"], use_terms=False)
    assert np.array_equal(fast.blocks[0].coefficients, slow.blocks[0].coefficients)


@pytest.mark.parametrize("method", ["theorem4", "theorem4-analysis", "dt-theorem4"])
def test_lmis_imposed_unsymmetrized_are_symmetric(method: str) -> None:
    """The LMIs a method imposes with ``symmetric=True`` (not symmetrized: half the
    expression to compile) are symmetric at random values of the variables (to rounding),
    and the compiled program is the one the symmetrized LMIs give (relative 1e-14)."""
    import cvxpy.settings as s

    from lmisafe.methods import formulation as fm

    name = {"dt-theorem4": "example1-dt.yaml", "theorem4-analysis": "example2-analysis.yaml"}
    prob = lmisafe.load_problem(PROBLEMS / name.get(method, "example2.yaml"))
    if method == "theorem4":
        prob = lmisafe.load_problem(
            PROBLEMS / "example2.yaml", overrides=["design.formulation=exact"]
        )
    form = get_method(prob.method).formulate(prob)
    rng = np.random.default_rng(3)
    for v in form.variables.values():
        val = rng.standard_normal(v.shape)
        v.value = (val + val.T) / 2 if v.is_symmetric() and len(v.shape) == 2 else val
    for lmi_name, e in form.lmis.items():
        if len(e.shape) == 2 and e.shape[0] > 1:
            M = np.asarray(e.value)
            assert np.abs(M - M.T).max() <= 1e-14 * max(1.0, np.abs(M).max()), lmi_name
    real = fm.Formulation.lmi

    def always_sym(
        self: Any, name: str, M: Any, *, strict: bool = True, symmetric: bool = False, **kw: Any
    ) -> None:
        real(self, name, M, strict=strict, symmetric=False, **kw)

    A1 = form.cvx_problem().get_problem_data(cp.CLARABEL)[0][s.A]
    fm.Formulation.lmi = always_sym  # type: ignore[method-assign]
    try:
        ref = get_method(prob.method).formulate(prob)
    finally:
        fm.Formulation.lmi = real  # type: ignore[method-assign]
    A2 = ref.cvx_problem().get_problem_data(cp.CLARABEL)[0][s.A]
    assert A1.shape == A2.shape
    assert abs(A1 - A2).max() <= 1e-14 * abs(A2).max()
