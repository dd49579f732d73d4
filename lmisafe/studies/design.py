"""``design()``: the Python API the ``lmisafe design`` command is a thin layer over::

    import lmisafe
    prob = lmisafe.load_problem("problems/example2.yaml")
    res = lmisafe.design(prob)
    res.status, res.certificate["barrier"]["P"]

One convex program when the problem is one (:func:`lmisafe.studies.pipeline.design_once`);
a search over programs when a scalar cannot be a variable of one SDP (paper formulation with
``max-h`` or ``design.sigma1: auto``: :mod:`lmisafe.studies.search`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from lmisafe.solving.settings import DEFAULT_SETTINGS, SolverSettings
from lmisafe.status import Status
from lmisafe.studies.pipeline import DesignResult, closed_loop_precheck, design_once
from lmisafe.studies.search import design_searched

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation
    from lmisafe.model.problem import Problem

__all__ = ["DesignResult", "design", "searched"]


def searched(problem: Problem) -> bool:
    """Whether the problem needs a sequence of programs (:mod:`lmisafe.studies.search`)."""
    d = problem.design
    return d.formulation == "paper" and (d.sigma1_auto or d.objective == "max-h")


def design(
    problem: Problem,
    formulation: Formulation | None = None,
    *,
    solver_margins: bool = True,
    settings: SolverSettings = DEFAULT_SETTINGS,
) -> DesignResult:
    """Solve the problem's method and return a verified certificate, or say why not.

    Parameters
    ----------
    problem : Problem
        From :func:`lmisafe.load_problem` (or :func:`lmisafe.problem_from_dict`).
    formulation : Formulation, optional
        A formulation built earlier for a problem of the same structure (a sweep re-uses
        it); its data are reset to ``problem``'s.  Given, exactly that one program is solved.
    solver_margins : bool
        Record each LMI's smallest eigenvalue in the solver's coordinates (see
        :func:`~lmisafe.studies.pipeline.design_once`).
    settings : SolverSettings
        The solvers' options and the direct path (:mod:`lmisafe.solving.settings`).

    Returns
    -------
    DesignResult
        ``status`` is ``feasible`` only if the certificate passed the independent check.
    """
    if formulation is None and searched(problem):
        pre = closed_loop_precheck(problem)
        if pre is not None:
            return DesignResult(Status.INFEASIBLE, pre[0], problem, evidence=pre[1])
        return design_searched(problem, settings)
    return design_once(problem, formulation, solver_margins=solver_margins, settings=settings)
