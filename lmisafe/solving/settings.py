"""The solvers' settings as one value: :class:`SolverSettings`.

The solve policy (:func:`lmisafe.solving.policy.run_policy`) and the direct path
(:func:`lmisafe.solving.direct.solve_direct`) take it as an argument; nothing reads solver
options from module state.  A caller that wants other options builds another value::

    from dataclasses import replace
    quick = replace(SolverSettings(), scs={**SolverSettings().scs, "time_limit_secs": 10.0})
    plain = SolverSettings(direct=False)  # Clarabel through cvxpy's Problem.solve

Formulation options (e.g. the reduced containment blocks) are not solver settings: they are
arguments of a method's ``formulate`` (:mod:`lmisafe.methods.containment`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

__all__ = ["DEFAULT_SETTINGS", "SCS_DEFAULTS", "SolverSettings"]

#: SCS's options in the policy: no warm start (a sweep's previous point is no help to a
#: first-order method near the feasibility boundary), tight tolerances, many iterations.
SCS_DEFAULTS: Mapping[str, Any] = MappingProxyType(
    {
        "warm_start": False,
        "eps_abs": 1e-9,
        "eps_rel": 1e-9,
        "max_iters": 100_000,
    }
)


def _frozen(options: Mapping[str, Any]) -> Mapping[str, Any]:
    """A read-only copy of ``options``."""
    return MappingProxyType(dict(options))


@dataclass(frozen=True)
class SolverSettings:
    """Options for every solver call of the solve policy.

    Parameters
    ----------
    scs : mapping
        Keyword options of ``Problem.solve(solver=SCS)`` (default :data:`SCS_DEFAULTS`).
    clarabel : mapping
        Clarabel's settings (its own defaults for anything not given; default none).
    ipm : mapping
        Options of :func:`lmisafe.solving.ipm.solve` over ``ipm.SETTINGS`` (default none).
    qics : mapping
        Options of ``qics.Solver`` (:mod:`lmisafe.solving.qics_backend`; default: 100
        iterations, quiet).
    prove_infeasibility : bool
        Check a Farkas certificate after a solver's "infeasible" (the policy's ``refute``);
        off, such an attempt ends ``undecided``.  A search step that only asks "certified or
        not" turns it off (:mod:`lmisafe.studies.search`).
    direct : bool
        Solve Clarabel through :func:`lmisafe.solving.direct.solve_direct` (cvxpy's compiled
        data, primal values only) instead of ``Problem.solve`` (default True).

    Notes
    -----
    The mappings are stored as read-only copies, so a value shared between calls cannot be
    changed by one of them; derive a changed value with :func:`dataclasses.replace`.
    """

    scs: Mapping[str, Any] = field(default_factory=lambda: SCS_DEFAULTS)
    clarabel: Mapping[str, Any] = field(default_factory=dict)
    ipm: Mapping[str, Any] = field(default_factory=dict)
    qics: Mapping[str, Any] = field(default_factory=dict)
    direct: bool = True
    prove_infeasibility: bool = True

    def __post_init__(self) -> None:
        for name in ("scs", "clarabel", "ipm", "qics"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))

    def options(self, solver: str) -> dict[str, Any]:
        """A fresh dict of the options for ``solver`` (``scs``, ``clarabel``, ``ipm``, ``qics``)."""
        if solver not in ("scs", "clarabel", "ipm", "qics"):
            raise ValueError(f"no settings for a solver named {solver!r}")
        return dict(getattr(self, solver))


#: The policy's settings when a caller gives none.
DEFAULT_SETTINGS = SolverSettings()
