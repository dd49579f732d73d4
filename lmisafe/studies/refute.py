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

__all__ = ["refuter"]


def refuter(form: Formulation) -> Callable[[Attempt], FarkasEvidence | None]:
    """The ``refute`` strategy for ``form`` (module docstring)."""

    def refute(att: Attempt) -> FarkasEvidence | None:
        program = formulation_program(form, att.bounded)
        note = form.bounded_note if att.bounded else ""
        ev = None
        for who, duals in ray_proposals(form, att.bounded, att.ray):
            ev = prove(program, duals, att.bounded, note)
            att.message = (
                att.message
                + f" Farkas ray from {who}: "
                + ("proved" if ev.proved else "not proved")
            ).strip()
            if ev.proved:
                return ev
        return ev

    return refute
