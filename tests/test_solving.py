"""The solving layer: the speed-ups of issue 9 leave the answers unchanged (no timing here).

* the reduced form of (22)-(25) (``formulate(problem, reduced=True)``, the default, see
  :mod:`lmisafe.methods.containment`) against the full 2n_x-block form
  (``reduced=False``): the same P (the paper's, for Example 2), the same h limit of
  Example 1, verified certificates for every method and formulation that uses it.
* the direct Clarabel path (:mod:`lmisafe.solving.direct`) against ``Problem.solve``
  (``SolverSettings(direct=False)``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import lmisafe
from lmisafe.methods import get_method
from lmisafe.solving.settings import SolverSettings
from lmisafe.studies.pipeline import DesignResult

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def _design(reduced: bool, path: str, *overrides: str) -> DesignResult:
    """The design with the containments in the reduced or the full form (none of the
    problems here needs a search, so the given formulation is the whole design)."""
    prob = lmisafe.load_problem(PROBLEMS / path, list(overrides))
    form = get_method(prob.method).formulate(prob, reduced=reduced)  # type: ignore[call-arg]
    return lmisafe.design(prob, formulation=form)


def _design_with(settings: SolverSettings, problem: lmisafe.Problem) -> DesignResult:
    """``lmisafe.design(problem)`` with the policy run under ``settings``."""
    return lmisafe.design(problem, settings=settings)


def _P(res: DesignResult) -> np.ndarray:
    assert res.status == "feasible", res.message
    assert res.certificate is not None
    assert lmisafe.verify_certificate(res.certificate).valid
    return np.asarray(res.certificate["barrier"]["P"], dtype=float)


def test_solver_settings_are_a_read_only_value_with_the_policys_defaults() -> None:
    import dataclasses

    st = SolverSettings()
    assert dict(st.scs) == {
        "warm_start": False,
        "eps_abs": 1e-9,
        "eps_rel": 1e-9,
        "max_iters": 100_000,
    }
    assert dict(st.clarabel) == {} and dict(st.ipm) == {} and st.direct is True
    with pytest.raises(dataclasses.FrozenInstanceError):
        st.direct = False  # type: ignore[misc]
    with pytest.raises(TypeError):
        st.scs["eps_abs"] = 1.0  # type: ignore[index]
    given = {"max_iter": 50}
    mine = SolverSettings(ipm=given)
    given["max_iter"] = 1
    assert mine.options("ipm") == {"max_iter": 50}  # a copy, not the caller's dict
    mine.options("ipm")["max_iter"] = 2
    assert mine.ipm["max_iter"] == 50
    quick = dataclasses.replace(st, scs={**st.scs, "time_limit_secs": 10.0})
    assert quick.scs["time_limit_secs"] == 10.0 and "time_limit_secs" not in st.scs


def test_reduced_form_gives_the_papers_P_for_example2() -> None:
    P_red, P_full = _P(_design(True, "example2.yaml")), _P(_design(False, "example2.yaml"))
    paper = np.array([[1.5953, 0.4833], [0.4833, 1.3924]])
    np.testing.assert_allclose(P_red, paper, atol=1e-4)
    np.testing.assert_allclose(P_red, P_full, rtol=1e-4)


@pytest.mark.parametrize(
    ("path", "overrides"),
    [
        ("example1.yaml", ()),
        ("example1.yaml", ("design.formulation=exact",)),
        ("example1.yaml", ("design.sigma1=0.7",)),
        ("example2.yaml", ("design.formulation=exact",)),
        ("nominal.yaml", ()),
        ("nominal.yaml", ("design.formulation=exact",)),
        ("example1.yaml", ("design.objective=max-logdet",)),
    ],
)
def test_reduced_and_full_forms_agree(path: str, overrides: tuple[str, ...]) -> None:
    red, full = _design(True, path, *overrides), _design(False, path, *overrides)
    P_red, P_full = _P(red), _P(full)
    np.testing.assert_allclose(P_red, P_full, rtol=2e-3, atol=1e-5)
    assert red.certificate is not None and full.certificate is not None
    if red.certificate["formulation"] == "paper":
        # the reduced form writes the largest level p the multipliers allow: p < min(sigma1 s, 1)
        m = red.certificate["multipliers"]["sigma1"] * red.problem.s
        if red.problem.method.startswith("theorem4"):
            m = min(m, 1.0)
        p = red.certificate["barrier"]["p"]
        assert m - 2e-6 <= p < m
        assert p >= full.certificate["barrier"]["p"]


@pytest.mark.parametrize("reduced", [True, False])
def test_reduced_form_keeps_the_h_limit_of_example1(reduced: bool) -> None:
    assert _design(reduced, "example1.yaml", "initial.h=0.69").status == "feasible"
    assert _design(reduced, "example1.yaml", "initial.h=0.70").status == "infeasible"


def test_reduced_paper_form_has_only_nx_blocks() -> None:
    from lmisafe.studies.pipeline import build_formulation

    prob = lmisafe.load_problem(PROBLEMS / "example2.yaml")
    form = build_formulation(prob)
    n = prob.n_x
    sizes = {name: max(e.shape, default=1) for name, e in form.lmis.items()}
    assert sizes["(24) reduced: W - tau H^-1"] == n
    assert sizes["(25) reduced: S^-1/sigma1 - W"] == n
    assert "p" not in form.variables and "p < 1" not in form.lmis


def _design_direct(direct: bool, path: str, *overrides: str) -> DesignResult:
    prob = lmisafe.load_problem(PROBLEMS / path, list(overrides))
    return _design_with(SolverSettings(direct=direct), prob)


@pytest.mark.parametrize(
    ("path", "overrides"),
    [
        ("example1.yaml", ()),
        ("example2.yaml", ()),
        ("example2.yaml", ("design.formulation=exact",)),
        ("nominal.yaml", ()),
        ("example2-theorem3.yaml", ()),
        ("example2-analysis.yaml", ()),
    ],
)
def test_direct_clarabel_gives_the_same_certificate_as_cvxpy_solve(
    path: str, overrides: tuple[str, ...]
) -> None:
    a, b = _design_direct(True, path, *overrides), _design_direct(False, path, *overrides)
    assert a.status == b.status == "feasible", (a.message, b.message)
    assert a.certificate is not None and b.certificate is not None
    for sec in ("controller", "barrier", "multipliers"):
        for key, val in b.certificate.get(sec, {}).items():
            np.testing.assert_allclose(
                np.asarray(a.certificate[sec][key], dtype=float),
                np.asarray(val, dtype=float),
                rtol=1e-7,
                atol=1e-10,
                err_msg=f"{path} {sec}.{key}",
            )
    assert a.certificate["solver"]["iterations"] == b.certificate["solver"]["iterations"]


def test_direct_clarabel_reports_infeasibility_like_cvxpy() -> None:
    a = _design_direct(True, "example1.yaml", "initial.h=0.70")
    b = _design_direct(False, "example1.yaml", "initial.h=0.70")
    assert a.status == b.status == "infeasible"
    assert [(x.solver, x.bounded) for x in a.attempts] == [
        (x.solver, x.bounded) for x in b.attempts
    ]
    assert a.attempts[-1].status == b.attempts[-1].status == "infeasible"
    for x, y in zip(a.attempts[:-1], b.attempts[:-1], strict=True):
        # Clarabel's InsufficientProgress: cvxpy says solver_error, the direct path hands the
        # iterate to the check as optimal_inaccurate, which rejects it
        assert x.status == y.status or (
            (x.status, y.status) == ("optimal_inaccurate", "solver_error") and x.verified is False
        )


def test_fallback_keeps_one_compiled_program_per_solver() -> None:
    from lmisafe.solving import direct
    from lmisafe.solving.policy import _call
    from lmisafe.studies.pipeline import build_formulation

    prob = lmisafe.load_problem(PROBLEMS / "example1.yaml")
    form = build_formulation(prob)
    _call(form, "clarabel", False, False)
    clar = form.cvx_problem(False, "clarabel")
    compiled = direct._COMPILED[clar]
    _call(form, "scs", False, False)
    assert form.cvx_problem(False, "scs") is not clar
    _call(form, "clarabel", False, False)
    assert form.cvx_problem(False, "clarabel") is clar
    assert direct._COMPILED[clar] is compiled  # not recompiled after the SCS attempt


def test_solver_auto_records_its_choice_and_reason() -> None:
    res = lmisafe.design(lmisafe.load_problem(PROBLEMS / "example2.yaml", ["solver.name=auto"]))
    assert res.status == "feasible"
    assert res.certificate is not None
    auto = res.certificate["solver"]["auto"]
    assert auto["chose"] == "clarabel" == res.certificate["solver"]["name"]
    assert "n_x = 2, N = 8" in auto["reason"]
    assert lmisafe.verify_certificate(res.certificate).valid
    np.testing.assert_allclose(
        res.certificate["barrier"]["P"], [[1.5953, 0.4833], [0.4833, 1.3924]], atol=1e-4
    )


def test_direct_re_solve_with_new_data_matches_a_fresh_cvxpy_solve() -> None:
    """The re-applied parameter map (sweep path) gives what a fresh program gives."""
    from lmisafe.studies.design import design
    from lmisafe.studies.pipeline import build_formulation

    base = lmisafe.load_problem(PROBLEMS / "example1.yaml")
    form = build_formulation(base)
    assert design(base, formulation=form).status == "feasible"
    other = base.with_changes(h=0.5)
    a = design(other, formulation=form)  # re-solve on the stashed compiled program
    b = _design_with(SolverSettings(direct=False), other)
    assert a.certificate is not None and b.certificate is not None
    np.testing.assert_allclose(
        a.certificate["barrier"]["P"], b.certificate["barrier"]["P"], rtol=1e-7
    )
    np.testing.assert_allclose(
        a.certificate["controller"]["K"], b.certificate["controller"]["K"], rtol=1e-7
    )
