"""``design()``: problem -> formulation -> solve policy -> certificate -> independent check.

This is the Python API the ``lmisafe design`` command is a thin layer over::

    import lmisafe
    prob = lmisafe.load_problem("problems/example2.yaml")
    res = lmisafe.design(prob)
    res.status, res.certificate["barrier"]["P"]
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from . import __version__
from .certificate import FORMAT, VERSION, jsonable
from .methods import get_method
from .problem import Problem
from .verify import Report, verify_certificate

if TYPE_CHECKING:
    from .formulation import Formulation
    from .solve import Attempt

__all__ = ["DesignResult", "build_formulation", "design"]

RETURN_CODES = {"feasible": 0, "infeasible": 1, "failed": 3}


@dataclass
class DesignResult:
    """Outcome of :func:`design`.

    Attributes
    ----------
    status : str
        ``feasible`` (a certificate that passed the independent check), ``infeasible`` or
        ``failed`` (solver or numerical failure; nothing trusted).
    message : str
    certificate : dict or None
        The certificate (plain JSON types), only when feasible.
    report : Report or None
        The independent check of the certificate.
    attempts : list of Attempt
    """

    status: str
    message: str
    problem: Problem
    certificate: dict[str, Any] | None = None
    report: Report | None = None
    attempts: list[Attempt] = field(default_factory=list)

    @property
    def return_code(self) -> int:
        return RETURN_CODES[self.status]

    @property
    def feasible(self) -> bool:
        return self.status == "feasible"


def build_formulation(problem: Problem) -> Formulation:
    """The cvxpy formulation of the problem's method (imports cvxpy)."""
    return get_method(problem.method).formulate(problem)


def _certificate(
    problem: Problem,
    parts: dict[str, Any],
    att: Attempt,
    form: Formulation,
    solver_margins: bool = True,
) -> dict[str, Any]:
    cert: dict[str, Any] = {
        "format": FORMAT,
        "version": VERSION,
        "lmisafe_version": __version__,
        "method": problem.method,
        "objective": problem.design.objective,
        "formulation": problem.design.formulation,
        "margin": problem.design.margin,
        "problem": problem.to_dict(),
    }
    cert.update(jsonable(parts))
    if solver_margins:  # for the record only (the check never reads them)
        cert["solver_margins"] = jsonable(form.solver_margins())
    cert["solver"] = {
        "name": att.solver,
        "status": att.status,
        "bounded": att.bounded,
        "solve_time": att.solve_time,
        "compile_time": att.compile_time,
        "wall_time": att.wall_time,
        "iterations": att.iterations,
    }
    return cert


def design(
    problem: Problem,
    formulation: Formulation | None = None,
    *,
    solver_margins: bool = True,
) -> DesignResult:
    """Solve the problem's method and return a verified certificate, or say why not.

    Parameters
    ----------
    problem : Problem
        From :func:`lmisafe.load_problem` (or :func:`lmisafe.problem_from_dict`).
    formulation : Formulation, optional
        A formulation built earlier for a problem of the same structure (a sweep re-uses
        it); its data are reset to ``problem``'s.
    solver_margins : bool
        Record each LMI's smallest eigenvalue in the solver's coordinates
        (``solver_margins``).  Evaluating them through cvxpy costs more than the solve on
        small problems, and the independent check does not read them, so a sweep that
        keeps no certificate turns them off.

    Returns
    -------
    DesignResult
        ``status`` is ``feasible`` only if the certificate passed :func:`verify_certificate`.
    """
    from .solve import run_policy

    form = formulation if formulation is not None else build_formulation(problem)
    if formulation is not None:
        form.set_data(problem)
    holder: dict[str, Any] = {}

    def gate(att: Attempt) -> tuple[bool, Any]:
        try:
            parts = form.extract()
            cert = _certificate(problem, parts, att, form, solver_margins)
            report = verify_certificate(cert, source="candidate")
        except (ValueError, ArithmeticError, TypeError) as e:  # singular W, NaN, ...
            att.message = (att.message + f" candidate unusable: {e}").strip()
            return False, None
        if not report.valid:
            att.message = (att.message + " " + report.message).strip()
            return False, None
        holder["report"] = report
        return True, cert

    outcome = run_policy(form, problem, gate)
    res = DesignResult(outcome.verdict, outcome.message, problem, attempts=outcome.attempts)
    if outcome.verdict == "feasible":
        cert = outcome.accepted
        report = holder["report"]
        cert["margins"] = [r.to_dict() for r in report.results]
        cert["solver"]["attempts"] = [a.to_dict() for a in outcome.attempts]
        res.certificate = cert
        res.report = report
    return res
