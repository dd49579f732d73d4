"""The policy's ``refute`` strategy: a solver said "infeasible"; is it proved?

:func:`refuter` returns the callable :func:`lmisafe.solving.policy.run_policy` calls after
an attempt that reported infeasibility: it asks Clarabel for a dual ray of that attempt's
program (:func:`lmisafe.solving.farkas.dual_ray`) and decides it independently
(:func:`lmisafe.checking.infeasibility.prove`), so that the solving layer never needs to
know how a proof is checked.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from lmisafe.checking.infeasibility import FarkasEvidence, prove
from lmisafe.methods.operator import formulation_program
from lmisafe.solving.farkas import dual_ray

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation
    from lmisafe.solving.policy import Attempt

__all__ = ["refuter"]


def refuter(form: Formulation) -> Callable[[Attempt], FarkasEvidence | None]:
    """The ``refute`` strategy for ``form`` (module docstring)."""

    def refute(att: Attempt) -> FarkasEvidence | None:
        duals = dual_ray(form, att.bounded)
        if duals is None:
            return None
        program = formulation_program(form, att.bounded)
        return prove(program, duals, att.bounded, form.bounded_note if att.bounded else "")

    return refute
