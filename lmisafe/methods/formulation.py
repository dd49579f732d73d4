"""A method's convex program in cvxpy: variables, named LMIs with explicit margins, the
problem-data Parameters, and how to read a candidate certificate off a solution.

Strict inequalities do not exist numerically: every strict LMI ``M > 0`` of the paper is
imposed as ``M >= margin * I`` with ``margin = design.margin``, recorded in the certificate.
The problem data that a sweep may change (h, s, sigma1, mu_0, a given K...) enter as cvxpy
Parameters, so the same compiled problem is re-solved (DPP) instead of rebuilt.

A method whose extraction solves a small program of its own (Theorem 3's OP1 (21)) does not
call a solver or read its status: it is handed an :data:`AuxSolve`, the solve policy's
:func:`lmisafe.solving.policy.solve_auxiliary` (``run_policy`` sets it as
:attr:`Formulation.aux_solve` before a candidate is extracted), since ``methods`` cannot
import ``solving``.

Balanced coordinates.  A Formulation built by :func:`lmisafe.studies.pipeline.build_formulation`
is the program of the problem in balanced coordinates (x = T x~, u = D u~,
:mod:`lmisafe.methods.scaling`): its constants and Parameters hold the balanced data, and its
:attr:`Formulation.scaling` is the one fixed change of coordinates of its whole life (a sweep
re-solves it with new data: :meth:`Formulation.set_data` takes the *user's* problem and hands
the method the problem scaled with that scaling).  :meth:`Formulation.extract` returns the
balanced numbers; the pipeline maps them back before it builds a certificate.

Imported only by code paths that solve (it imports cvxpy).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import cvxpy as cp
import numpy as np

from lmisafe.model.problem import Problem

__all__ = [
    "AuxSolve",
    "Coordinates",
    "Formulation",
    "best_on_grid",
    "decrease_scale",
    "lmis_hold",
    "sector_multiplier",
]

#: Solves an auxiliary cvxpy Problem with the named solver (the problem's ``solver.name``;
#: the callee picks the actual solver) and returns (usable, status): whether the variables
#: hold a point to use, and the solver's status for the record only.
AuxSolve = Callable[[Any, str], tuple[bool, str]]


class Coordinates(Protocol):
    """A change of coordinates of the problem data (:class:`lmisafe.methods.scaling.Scaling`
    is the one lmisafe uses; ``methods`` does not import ``solving``)."""

    def scale(self, problem: Problem) -> Problem:
        """The problem's data in the program's (balanced) coordinates."""
        ...


class Formulation:
    """The convex program of one method for one problem structure.

    Parameters
    ----------
    method : str
        Registry name of the method.
    problem : Problem
        The problem it was built for (its structure: n_x, n_u, N, method, objective).

    Attributes
    ----------
    lmis : dict
        Name -> cvxpy expression that must be > 0 (W-coordinates, the solver's own).
    params : dict
        Name -> cvxpy Parameter holding problem data; set by :meth:`set_data`.
    aux_solve : AuxSolve or None
        The solver :meth:`extract` hands a method's auxiliary program (Theorem 3's OP1) when
        it is given none; set by the solve policy.
    scaling : Coordinates or None
        The change of coordinates the program was built in (set by
        :func:`lmisafe.studies.pipeline.build_formulation`; None: the problem's own
        coordinates).  Fixed for the formulation's lifetime.
    problem_data : Problem
        The data the Parameters hold, in the program's coordinates (what :meth:`extract`
        reads).
    """

    def __init__(self, method: str, problem: Problem) -> None:
        self.method = method
        self.margin = problem.design.margin
        #: The margin of a *decrease* LMI (``lmi(..., decrease=True)``): ``margin`` times the
        #: program's own time scale (:func:`decrease_scale`), so that a discrete model's
        #: per-step conditions, which are O(step) of the continuous ones, ask the same.
        self.decrease_margin = self.margin * decrease_scale(problem)
        #: Name -> the margin each strict LMI was imposed with (0 for a non-strict one).
        self.lmi_margins: dict[str, float] = {}
        self.constraints: list[Any] = []
        self.bounded_constraints: list[Any] = []
        #: What the bounded variant adds, in words, for a verdict's message ("Y <= 1000 I").
        self.bounded_note = ""
        self.lmis: dict[str, Any] = {}
        self.params: dict[str, cp.Parameter] = {}
        self.variables: dict[str, Any] = {}
        self.objective: Any = cp.Minimize(0)
        self._extract: Callable[[Problem, AuxSolve | None], dict[str, Any]] | None = None
        self.aux_solve: AuxSolve | None = None
        self._set_data: Callable[[Problem], None] | None = None
        self._problems: dict[tuple[bool, str], cp.Problem] = {}
        self.problem_data = problem
        self.scaling: Coordinates | None = None

    # -- building -----------------------------------------------------------------
    def param(self, name: str, shape: tuple[int, ...] = (), **kw: Any) -> cp.Parameter:
        """A data Parameter (value set by :meth:`set_data`)."""
        par = cp.Parameter(shape, name=name, **kw)
        self.params[name] = par
        return par

    def var(self, name: str, shape: tuple[int, ...] = (), **kw: Any) -> cp.Variable:
        v = cp.Variable(shape, name=name, **kw)
        self.variables[name] = v
        return v

    def lmi(
        self,
        name: str,
        M: Any,
        *,
        strict: bool = True,
        symmetric: bool = False,
        decrease: bool = False,
    ) -> None:
        """Impose ``sym(M) >= margin I`` (strict) or ``sym(M) >= 0``.

        ``symmetric=True``: M is symmetric by construction (the caller's promise, checked for
        every such LMI by tests/test_congruence.py), so it is imposed as it is -- the
        symmetrization would double the expression cvxpy compiles (48 x 16: 1.9 s -> 1.0 s).
        ``decrease=True``: the LMI is a decrease condition along the dynamics ((26),
        (dt-26), (dt-D), (dt-L)...), imposed with :attr:`decrease_margin`.
        """
        Ms = M if symmetric else (M + M.T) / 2
        n = Ms.shape[0]
        self.lmis[name] = Ms
        m = (self.decrease_margin if decrease else self.margin) if strict else 0.0
        self.lmi_margins[name] = m
        self.constraints.append(Ms >> m * np.eye(n))

    def scalar(self, name: str, e: Any, *, strict: bool = True) -> None:
        """Impose ``e >= margin`` (strict) or ``e >= 0`` (elementwise for a vector)."""
        self.lmis[name] = e
        self.lmi_margins[name] = self.margin if strict else 0.0
        self.constraints.append(e >= (self.margin if strict else 0.0))

    def on_extract(self, fn: Callable[[Problem, AuxSolve | None], dict[str, Any]]) -> None:
        """``fn(problem, aux_solve)``: the certificate sections at the variables' values;
        ``aux_solve`` (possibly None) solves any auxiliary program the method needs."""
        self._extract = fn

    def on_set_data(self, fn: Callable[[Problem], None]) -> None:
        self._set_data = fn

    def complete(
        self,
        problem: Problem,
        set_data: Callable[[Problem], None],
        extract: Callable[[Problem, AuxSolve | None], dict[str, Any]],
        changes: Callable[[], dict[str, float]] | None = None,
    ) -> Formulation:
        """The tail every method's ``formulate`` shares: register ``set_data`` and
        ``extract`` (whose sections get ``problem_changes``, e.g. the certified level of
        max-h, when ``changes()`` has any), load ``problem``'s data, return the formulation."""

        def sections(pr: Problem, aux: AuxSolve | None) -> dict[str, Any]:
            out = extract(pr, aux)
            found = changes() if changes is not None else {}
            if found:
                out["problem_changes"] = found
            return out

        self.on_set_data(set_data)
        self.on_extract(sections)
        self.set_data(problem)
        return self

    # -- using ----------------------------------------------------------------------
    def set_data(self, problem: Problem) -> None:
        """Load a problem's data into the Parameters (same structure as built for).

        ``problem`` is in the user's coordinates: with a :attr:`scaling`, the method's data
        hook receives ``scaling.scale(problem)`` (the scaling the program was built with, so
        the re-solved program stays the compiled one).
        """
        if self.scaling is not None:
            problem = self.scaling.scale(problem)
        if self._set_data is not None:
            self._set_data(problem)
        self.problem_data = problem

    def cvx_problem(self, bounded: bool = False, solver: str | None = None) -> cp.Problem:
        """The cvxpy Problem (cached, so cvxpy reuses its compilation across solves).

        ``bounded`` adds :attr:`bounded_constraints` (e.g. Y <= y_max I in Theorem 4), which
        lets an interior-point solver prove infeasibility where the plain problem is only
        asymptotically infeasible.  One Problem per (``bounded``, ``solver``): cvxpy caches
        one compiled chain per Problem object, so a fallback to another solver does not throw
        away the first solver's compilation (the next point of a sweep would recompile).
        Clarabel, ``ipm`` and ``qics`` share one.
        """
        # lmisafe's ipm and the QICS adapter read the same compiled data as Clarabel
        key = (bounded, "clarabel" if solver in (None, "ipm", "qics") else solver)
        if key not in self._problems:
            cons = self.constraints + (self.bounded_constraints if bounded else [])
            self._problems[key] = cp.Problem(self.objective, cons)
        return self._problems[key]

    @property
    def has_bounded_variant(self) -> bool:
        return bool(self.bounded_constraints)

    def extract(self, aux_solve: AuxSolve | None = None) -> dict[str, Any]:
        """Certificate sections (controller, barrier, multipliers, variables) from the
        variables' current values.

        Parameters
        ----------
        aux_solve : AuxSolve, optional
            Solves an auxiliary program of the extraction (Theorem 3's OP1); default
            :attr:`aux_solve` (set by the solve policy).  Only methods with one need it.
        """
        if self._extract is None:
            raise RuntimeError(f"method {self.method} defines no extraction")
        solve = aux_solve if aux_solve is not None else self.aux_solve
        return self._extract(self.problem_data, solve)

    def solver_margins(self) -> list[dict[str, Any]]:
        """Smallest eigenvalue of each LMI at the current values, in the solver's coordinates
        (what the margin applied to), for the record."""
        out = []
        for name, e in self.lmis.items():
            val = e.value
            if val is None:
                continue
            arr = np.atleast_2d(np.asarray(val, dtype=float))
            if arr.shape[0] == arr.shape[1] and arr.shape[0] > 1:
                m = float(np.linalg.eigvalsh((arr + arr.T) / 2).min())
            else:
                m = float(arr.min())
            out.append({"name": name, "min_eig": m})
        return out


def sector_multiplier(f: Formulation, y: Any, y_max: float, inverse: str = "Y^-1") -> None:
    """Y = diag(y) > 0, the inverse of Lemma 1's sector multiplier T, and the bounded
    retry's Y <= y_max I (with which an interior-point solver can prove infeasibility; its
    "infeasible" then means no certificate with ``inverse`` >= I / y_max)."""
    f.scalar("Y > 0", y)
    f.bounded_constraints.append(y <= y_max)
    f.bounded_note = f"Y <= {y_max:g} I (no certificate with {inverse} >= I/{y_max:g})"


def sym_value(x: Any) -> np.ndarray:
    """A variable's value as a float array, symmetrized exactly ((a + b) / 2 is commutative)."""
    a = np.asarray(x, dtype=float)
    return (a + a.T) / 2.0


def inv_sym(W: np.ndarray) -> np.ndarray:
    """W^-1 for symmetric positive definite W, returned exactly symmetric."""
    Winv = np.linalg.solve(W, np.eye(W.shape[0]))
    return (Winv + Winv.T) / 2.0


def scalar_value(v: Any) -> float:
    """A scalar variable's value as a float (raises if the solver left it unset)."""
    if v.value is None:
        raise ValueError(f"variable {v.name()} has no value")
    return float(np.asarray(v.value, dtype=float).reshape(()))


def decrease_scale(problem: Problem) -> float:
    """The program's own time scale for its decrease LMIs: 1 in continuous time; for a
    discrete model, tau = max_i ||A_i - I||_2 (clipped to [1e-3, 1]), the size of one step's
    change of the state.  A ZOH at step T has A_d = I + A T + O(T^2): its decrease LMIs are
    T times the continuous ones to first order, so an absolute margin would mean 1/T times
    more per unit of time, and the largest h would not converge to the continuous one as
    T -> 0 (issue 26: Example 1 at T = 0.01, 0.692461 with margin 1e-6 against 0.69261 with
    1e-8).  The problem is the one the program is built on (balanced coordinates)."""
    if not problem.discrete:
        return 1.0
    n = problem.n_x
    tau = max(float(np.linalg.norm(np.asarray(A) - np.eye(n), 2)) for A in problem.A)
    return min(1.0, max(tau, DECREASE_SCALE_FLOOR))


#: The smallest decrease scale (a discrete model that barely moves per step keeps a margin
#: of at least 1e-3 times design.margin).
DECREASE_SCALE_FLOOR = 1e-3


def lmis_hold(f: Formulation, fraction: float) -> bool:
    """Whether every LMI of ``f`` holds at the variables' current values with ``fraction``
    of the margin it was imposed with (numpy, untrusted: a pre-check of a line search; the
    certificate is verified anyway)."""
    for name, e in f.lmis.items():
        margin = fraction * f.lmi_margins.get(name, f.margin)
        val = e.value
        if val is None:
            return False
        a = np.atleast_2d(np.asarray(val, dtype=float))
        if not np.all(np.isfinite(a)):
            return False
        lo = float(np.linalg.eigvalsh((a + a.T) / 2).min()) if a.shape[0] > 1 else a.min()
        if lo < margin:
            return False
    return True


def best_on_grid(
    f: Formulation,
    score: Callable[[], float],
    params: tuple[Any, ...],
    current: tuple[float, ...],
    points: Any,
    aux: AuxSolve,
    solver: str,
) -> tuple[float, ...]:
    """The line (or grid) search of a max-h program that is convex once the scalar
    Parameters ``params`` are fixed (the dilation's xi, the hull's lambda).

    The variables hold a solution at ``params`` = ``current``; ``score()`` is the objective
    at the variables' values (h for max-h).  The program is re-solved at every point of
    ``points`` (tuples of values, one per Parameter) by ``aux``; a point counts if its
    solution holds with half its margins (:func:`lmis_hold`).  The variables and the
    Parameters are left at the best score found (``current`` if no point beat it), which is
    returned."""
    import warnings

    variables = list(f.variables.values())
    best = (score(), current, [np.array(x.value) for x in variables])
    prob = cp.Problem(f.objective, f.constraints + f.bounded_constraints)
    for point in points:
        for par, value in zip(params, point, strict=True):
            par.value = value
        with warnings.catch_warnings():  # an inaccurate try is judged by lmis_hold()
            warnings.simplefilter("ignore", UserWarning)
            usable, _status = aux(prob, solver)
        if usable and lmis_hold(f, 0.5):
            hv = score()
            if np.isfinite(hv) and hv > best[0]:
                best = (hv, tuple(point), [np.array(v.value) for v in variables])
    for par, value in zip(params, best[1], strict=True):
        par.value = value
    for var, val in zip(variables, best[2], strict=True):
        var.value = val
    return best[1]
