"""The policy's ``refute`` strategy: a solver said "infeasible"; is it proved?

:func:`refuter` returns the callable :func:`lmisafe.solving.policy.run_policy` calls after
an attempt that reported infeasibility.  It decides each proposed dual ray of that
attempt's program independently (:func:`lmisafe.checking.infeasibility.prove`), in turn:
the solver's own (ipm's dual iterate, :attr:`~lmisafe.solving.policy.Attempt.ray`), then
Clarabel's and SCS's (:func:`lmisafe.solving.farkas.ray_proposals`, asked only when the
one before proves nothing), so that the solving layer never needs to know how a proof is
checked.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from lmisafe.checking.infeasibility import FarkasEvidence, prove
from lmisafe.methods.operator import formulation_program
from lmisafe.solving.farkas import ray_proposals

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation
    from lmisafe.solving.policy import Attempt

__all__ = ["RAY_SOLVERS_BELOW_NX", "refuter"]

#: Clarabel and SCS are asked for a ray only below this many states.  Their feasibility
#: solve is a whole interior-point (or first-order) run on the sparse KKT system with the
#: PSD cones' dense blocks: Clarabel took 238-305 s at 32 x 16 (docs/benchmarks.md) and, at
#: 64 x 16, held 24 GiB after two minutes (issue 21); there only the solver's own ray is
#: proposed, and without a proof the verdict is ``undecided``.
RAY_SOLVERS_BELOW_NX = 32


def refuter(
    form: Formulation, n_x: int | None = None
) -> Callable[[Attempt], FarkasEvidence | None]:
    """The ``refute`` strategy for ``form`` (module docstring); ``n_x``, the problem's state
    dimension, decides whether Clarabel and SCS are asked (:data:`RAY_SOLVERS_BELOW_NX`)."""
    solvers = n_x is None or n_x < RAY_SOLVERS_BELOW_NX

    def refute(att: Attempt) -> FarkasEvidence | None:
        program = formulation_program(form, att.bounded)
        note = form.bounded_note if att.bounded else ""
        ev = None
        for who, duals in ray_proposals(form, att.bounded, att.ray, solvers, program):
            who = f"{att.solver}'s own" if who == "own" else who
            ev = prove(program, duals, att.bounded, note)
            att.message = (
                att.message
                + f" Farkas ray from {who}: "
                + ("proved" if ev.proved else "not proved")
            ).strip()
            if ev.proved:
                return ev
        if not solvers:
            att.message = (
                att.message + f" (Clarabel and SCS are not asked for a ray at n_x >= "
                f"{RAY_SOLVERS_BELOW_NX}: minutes and GiBs there)"
            ).strip()
        return ev

    return refute
