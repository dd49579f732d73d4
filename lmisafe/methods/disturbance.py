"""The disturbance LMI blocks (issue 29), built once and asked by every method that takes a
``disturbance`` (``Method.disturbances``): x' = A_i x + B_i sat(Kx) + E_i w.

With the dead-zone psi = Kx - sat(Kx), V = x'Px and Lemma 1's sector condition
psi'T(psi - Gx) <= 0 on D_u (8), the method's decrease LMI ((26) for Theorem 4) gains one
row and column for w:

* **Energy** (int_0^inf w'w dt <= delta).  (26-E):
  ``[[He(A_i W + B_i R), B_i Y - Z', E_i], [*, -2Y, 0], [*, *, -kappa I]] < 0``, i.e. in
  P-coordinates (congruence with diag(P, T, I))
  ``-[[A_cl'P + P A_cl, P B - G'T, P E_i], [*, -2T, 0], [*, *, -kappa I]] > 0``, gives
  V' < kappa w'w while x is in E(P, 1) ⊆ D_u, so V(x(t)) <= V(x(0)) + kappa delta.  With
  I ⊆ E(P, 1 - kappa delta) every trajectory from I stays in B = E(P, 1) ⊆ S ∩ D_u (a
  continuation argument: it cannot reach the boundary of B).  kappa cannot be normalized to
  1 (infeasible on both paper examples, issue 29), and I ⊆ E(P, 1 - kappa delta) is
  bilinear (kappa W).  The program fixes the level rho of I in B (a Parameter):
  I ⊆ E(P, rho) (the containment of :mod:`lmisafe.methods.containment` applied to the
  initial set seen at level rho: E(rho H, h), or the vertices / sqrt(rho)) and
  ``kappa delta <= 1 - rho`` (linear in kappa), which imply I ⊆ E(P, 1 - kappa delta).
  ``max-disturbance`` minimizes kappa at that rho: delta = (1 - rho) / kappa.  Written with
  g = h / rho, the smallest kappa is convex in g (the optimum of a program jointly convex in
  (W, kappa, g)), so the level (1 - h/g) / kappa*(g) is quasi-concave in g and in rho: a
  one-scalar search finds it (:mod:`lmisafe.studies.disturbance`).
* **Amplitude** (w'w <= wbar^2 at every t).  (26-A): the S-procedure for "V' < 0 where
  V >= 1 and w'w <= wbar^2": ``He(.) + lambda W`` in the (1,1) block and ``-nu I`` for w,
  i.e. ``-[[A_cl'P + P A_cl + lambda P, P B - G'T, P E_i], [*, -2T, 0], [*, *, -nu I]] > 0``,
  gives V' < -lambda V + nu w'w <= -lambda (V - 1) with wbar^2 = lambda / nu: V decreases on
  the boundary of B = E(P, 1), which is therefore invariant; I ⊆ B as without disturbance.
  lambda > 0 is the searched scalar (a Parameter); ``max-disturbance`` minimizes nu,
  wbar = sqrt(lambda / nu); at a given wbar, ``nu wbar^2 <= lambda``.

The certificate's ``disturbance`` section holds kappa (energy) or lambda and nu (amplitude),
and the scalar that was fixed (rho); verify re-checks (26-E) / (26-A) at those numbers, and
for energy I ⊆ E(P, 1 - kappa delta) at the embedded level delta, in float and exactly.

References
----------
T. Hu, Z. Lin and B. M. Chen, Automatica 38(2) 2002, sec. 3-4; S. Tarbouriech et al.,
*Stability and Stabilization of Linear Systems with Saturating Actuators* (2011), ch. 5;
E. Fridman, A. Pila and U. Shaked, Automatica 39 (2003); Boyd et al., *LMIs in System and
Control Theory* (1994), sec. 6.1.3 (energy) and 6.1.4 (amplitude, the S-procedure).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.methods import Field
from lmisafe.methods.conditions import Condition, containment_conditions, is_exact, mm, scalar

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation
    from lmisafe.model.problem import Problem

__all__ = [
    "DEFAULT_LAMBDA",
    "DEFAULT_RHO",
    "FIELDS",
    "DisturbanceBlocks",
    "conditions",
    "extend_condition",
    "initial_at_level",
    "level_of",
    "values_from",
]

#: The certificate numbers the disturbance conditions read, by class (scalars: they do not
#: change with the state's or the input's units, w is never rescaled).
FIELDS: dict[str, dict[str, Field]] = {
    "energy": {"kappa": Field("disturbance.kappa", (), units=())},
    "amplitude": {
        "lambda": Field("disturbance.lambda", (), units=()),
        "nu": Field("disturbance.nu", (), units=()),
    },
}
#: The scalar a program is built at when the problem names none and no search sets it
#: (:mod:`lmisafe.studies.disturbance` searches it): rho for energy, lambda for amplitude.
DEFAULT_RHO = 0.5
DEFAULT_LAMBDA = 0.1


def initial_at_level(pr: Problem, rho: float) -> Problem:
    """The problem whose initial set, put inside E(P, 1) by the containment LMIs, puts the
    problem's I inside E(P, rho): E(H, h) ⊆ E(P, rho) iff E(rho H, h) ⊆ E(P, 1); for a
    polytope sqrt(h) conv{v_j}, the vertices / sqrt(rho)."""
    if rho == 1.0:
        return pr
    poly = pr.initial_polytope
    if poly is not None:
        poly = replace(poly, points=np.asarray(poly.points) / np.sqrt(rho))
    return pr.with_changes(H=rho * pr.H, initial_polytope=poly)


def scalar_of(pr: Problem) -> float:
    """The fixed scalar of the problem's program: its ``rho`` / ``lambda``, else the
    default."""
    d = pr.disturbance
    assert d is not None
    if d.scalar is not None:
        return d.scalar
    return DEFAULT_RHO if d.kind == "energy" else DEFAULT_LAMBDA


class DisturbanceBlocks:
    """The disturbance's variables, Parameters and extra LMIs in one formulation.

    ``extend(i, M, W, n)`` turns the method's decrease matrix at vertex i (the form that
    must be > 0, its first n rows the state) into (26-E) or (26-A); ``initial(pr)`` is the
    problem the containment LMIs must be given (:func:`initial_at_level`); ``sections`` and
    ``problem_changes`` are the certificate's numbers.
    """

    def __init__(self, f: Formulation, problem: Problem) -> None:
        dist = problem.disturbance
        assert dist is not None
        self.kind = dist.kind
        self.energy = dist.kind == "energy"
        self.max_level = problem.design.objective == "max-disturbance"
        n, m = problem.n_x, dist.n_w
        self.m = m
        self.E = [f.param(f"E_{i + 1}", (n, m)) for i in range(problem.N)]
        self.fixed = f.param("rho" if self.energy else "lambda", nonneg=True)
        self.cap: Any = None
        if self.energy:
            self.mult = f.var("kappa")
            f.scalar("kappa > 0", self.mult)
            if not self.max_level:
                self.cap = f.param("kappa_max", nonneg=True)  # (1 - rho) / delta
                f.scalar("kappa delta <= 1 - rho", self.cap - self.mult, strict=False)
        else:
            self.mult = f.var("nu")
            f.scalar("nu > 0", self.mult)
            if not self.max_level:
                self.cap = f.param("nu_max", nonneg=True)  # lambda / wbar^2
                f.scalar("nu wbar^2 <= lambda", self.cap - self.mult, strict=False)
        self.scalar = scalar_of(problem)
        perf = problem.performance
        self.Cz = self.Dz = None
        if perf is not None:  # z = Cz x + Dz sat(u): the L2 gain's row (energy only)
            self.Cz = f.param("Cz", perf.Cz.shape)
            self.Dz = f.param("Dz", perf.Dz.shape)

    @property
    def tag(self) -> str:
        """The suffix of the extended decrease LMI's equation: ``E`` or ``A``."""
        return "E" if self.energy else "A"

    @property
    def objective(self) -> Any:
        """``max-disturbance``: minimize kappa (energy) or nu (amplitude); ``min-l2-gain``:
        minimize kappa = gamma^2 at the given delta."""
        import cvxpy as cp

        return cp.Minimize(self.mult)

    def extend(
        self,
        i: int,
        M: Any,
        W: Any,
        n: int,
        *,
        last_rows: bool = False,
        R: Any = None,
        Y: Any = None,
    ) -> Any:
        """(26-E) / (26-A) at vertex i from the method's decrease matrix ``M`` (> 0): E_i
        enters the first n rows (continuous time: the state's) or, ``last_rows``, the last n
        (discrete time: the successor's block W of (dt-26)); the w block is kappa I or nu I,
        and lambda W is taken off the (1,1) block (amplitude).  The sign of the E column is
        immaterial (congruence with diag(I, -I))."""
        import cvxpy as cp

        k = M.shape[0]
        E = self.E[i]
        col: Any
        if k == n:
            col = E
        elif last_rows:
            col = cp.vstack([np.zeros((k - n, self.m)), E])
        else:
            col = cp.vstack([E, np.zeros((k - n, self.m))])
        if not self.energy:  # the S-procedure term lambda W in the (1,1) block of (26)
            lw = self.fixed * W
            if k > n:
                lw = cp.bmat([[lw, np.zeros((n, k - n))], [np.zeros((k - n, k))]])
            M = M - lw
        last = (
            self.mult * np.eye(self.m) if self.m > 1 else cp.reshape(self.mult, (1, 1), order="F")
        )
        out = cp.bmat([[M, -col], [-col.T, last]])
        if self.Cz is None or self.Dz is None:
            return out
        # the L2 gain's row: z = (Cz + Dz K) x + Dz psi, i.e. [Cz W + Dz R, Dz Y, 0] with I
        # (Schur complement of + z'z in V' + z'z - kappa w'w - sector < 0)
        assert R is not None and Y is not None
        nz, nu = self.Cz.shape[0], self.Dz.shape[1]
        rest = k + self.m - n - nu
        zrow = cp.hstack([self.Cz @ W + self.Dz @ R, self.Dz @ Y, np.zeros((nz, rest))])
        return cp.bmat([[out, zrow.T], [zrow, np.eye(nz)]])

    def initial(self, pr: Problem) -> Problem:
        """The problem for the containment LMIs: the initial set seen at level rho."""
        return initial_at_level(pr, self.scalar) if self.energy else pr

    def set_data(self, pr: Problem) -> None:
        dist = pr.disturbance
        assert dist is not None
        self.scalar = scalar_of(pr)
        for par, E in zip(self.E, dist.E, strict=True):
            par.value = np.asarray(E, dtype=float)
        if self.Cz is not None and self.Dz is not None and pr.performance is not None:
            self.Cz.value = pr.performance.Cz
            self.Dz.value = pr.performance.Dz
        self.fixed.value = self.scalar
        if self.cap is not None:
            if self.energy:
                self.cap.value = (1.0 - self.scalar) / dist.level
            else:
                self.cap.value = self.scalar / dist.level**2

    def sections(self) -> dict[str, Any]:
        """The certificate's ``disturbance`` section (the numbers verify reads, and the
        fixed scalar for the record)."""
        from lmisafe.methods.formulation import scalar_value

        v = scalar_value(self.mult)
        if self.energy:
            out: dict[str, Any] = {"kappa": v, "rho": self.scalar}
            if self.Cz is not None:  # informational: the L2 gain bound verify re-derives
                out["gamma"] = float(np.sqrt(v))
            return out
        return {"lambda": self.scalar, "nu": v}

    def problem_changes(self) -> dict[str, Any]:
        """The fixed scalar (the embedded problem names the program it is about) and, for
        ``max-disturbance``, the certified level rounded down (a smaller level is certified
        by the same numbers)."""
        from lmisafe.methods.containment import round_down
        from lmisafe.methods.formulation import scalar_value

        out: dict[str, Any] = {"disturbance_scalar": self.scalar}
        if self.max_level:
            v = scalar_value(self.mult)
            if not (v > 0 and np.isfinite(v)):
                raise ValueError(f"the solver's {'kappa' if self.energy else 'nu'} = {v!r}")
            lvl = (1.0 - self.scalar) / v if self.energy else float(np.sqrt(self.scalar / v))
            out["disturbance_level"] = round_down(lvl)
        return out


def blocks_for(f: Formulation, problem: Problem) -> DisturbanceBlocks | None:
    """The problem's disturbance blocks in ``f`` (None without a disturbance)."""
    return DisturbanceBlocks(f, problem) if problem.disturbance is not None else None


def changes_with(
    sets_changes: Callable[[], dict[str, Any]], dist: DisturbanceBlocks | None
) -> Callable[[], dict[str, Any]]:
    """A formulation's ``problem_changes``: the containment's (max-h's h) and the
    disturbance's (the fixed scalar, max-disturbance's level)."""

    def changes() -> dict[str, Any]:
        found: dict[str, Any] = dict(sets_changes())
        if dist is not None:
            found.update(dist.problem_changes())
        return found

    return changes


def condition_tag(v: Any, eq: str) -> str:
    """The equation of a decrease LMI with the disturbance's row: ``26-E`` / ``26-A``."""
    if "w_kind" not in v:
        return eq
    return f"{eq}-{'E' if v['w_kind'] == 'energy' else 'A'}"


def level_of(kind: str, scalar_value: float, mult: float) -> float:
    """The level a (rho, kappa) or (lambda, nu) pair certifies: (1 - rho)/kappa or
    sqrt(lambda/nu)."""
    if kind == "energy":
        return (1.0 - scalar_value) / mult
    return float(np.sqrt(scalar_value / mult))


def values_from(lookup: Any, problem: Problem) -> dict[str, Any]:
    """The values the disturbance conditions read: E_i, the class and level from the
    embedded problem, and the class's :data:`FIELDS` through ``lookup(path)`` (a number)."""
    dist = problem.disturbance
    if dist is None:
        return {}
    out: dict[str, Any] = {"E": list(dist.E), "w_level": dist.level, "w_kind": dist.kind}
    if problem.performance is not None:
        out["Cz"], out["Dz"] = problem.performance.Cz, problem.performance.Dz
    for name, fld in FIELDS[dist.kind].items():
        out["w_" + name] = lookup(fld.path)
    return out


def extend_condition(
    v: Any, i: int, M: np.ndarray, P: np.ndarray, through: np.ndarray | None = None
) -> np.ndarray:
    """The P-coordinate (26-E) / (26-A) at vertex i from the method's condition matrix
    ``M`` (> 0, its first n rows the state); ``M`` itself without a disturbance.

    Continuous time (``through`` None): ``[[M - lambda P (amplitude), -P E_i; 0],
    [*, kappa I or nu I]]``.  Discrete time, ``M`` = [[P, G'T], [T G, 2T]] - F'PF with
    F = ``through`` = [A_cl, B] (the non-Schur form (a)): the successor x+ = F [x; psi] + E w
    gives ``[[M - lambda P, -F'P E_i], [*, kappa I - E_i'P E_i]]`` (nu for amplitude):
    V(x+) - (1 - lambda) V(x) - kappa w'w - sector < 0."""
    if "w_kind" not in v:
        return M
    n, k = P.shape[0], M.shape[0]
    E = v["E"][i]
    m = E.shape[1]
    exact = is_exact(P) or M.dtype == object
    zero = 0 * P[0, 0]
    PE = mm(P, E)
    if through is None:
        col = np.vstack([PE, np.full((k - n, m), zero, dtype=PE.dtype)]) if k > n else PE
    else:
        col = mm(through.T, PE)
    if v["w_kind"] == "energy":
        last_mult = v["w_kappa"]
    else:
        last_mult = v["w_nu"]
        M = M.copy()
        M[:n, :n] = M[:n, :n] - v["w_lambda"] * P
    last = np.full((m, m), zero, dtype=object if exact else float)
    for j in range(m):
        last[j, j] = last_mult
    if through is not None:
        last = last - mm(E.T, PE)
    out = np.block([[M, -col], [-col.T, last]])
    if "Cz" in v:  # the L2 gain: ... - Fz'Fz, Fz = [Cz + Dz K, Dz, 0] (z'z added to V')
        Cz, Dz, K = v["Cz"], v["Dz"], v["K"]
        zero_w = np.full(
            (Cz.shape[0], k - n - Dz.shape[1] + m), zero, dtype=object if exact else float
        )
        Fz = np.hstack([Cz + mm(Dz, K), Dz, zero_w])
        out = out - mm(Fz.T, Fz)
    return out.astype(object) if exact else out


def conditions(v: Any, P: np.ndarray) -> list[Condition]:
    """The disturbance's own conditions besides the extended decrease LMIs: its multipliers
    positive and, for energy, I ⊆ E(P, 1 - kappa delta) (the initial set's kind asked by
    :func:`~lmisafe.methods.conditions.containment_conditions`)."""
    if "w_kind" not in v:
        return []
    if v["w_kind"] == "energy":
        kappa = v["w_kappa"]
        out = [Condition("kappa > 0", "26-E", "scalar", scalar(kappa))]
        level = 1 - kappa * v["w_level"]
        out.append(Condition("1 - kappa delta > 0", "26-E", "scalar", scalar(level)))
        only_initial = {**v, "S_given": False, "S_faces_F": None, "S_faces_g": None}
        for c in containment_conditions(only_initial, P, level):
            out.append(
                Condition(
                    c.name.replace("I ⊆ B", "I ⊆ E(P, 1 - kappa delta)"),
                    "26-E",
                    c.kind,
                    c.matrix,
                    c.strict,
                )
            )
        return out
    lam, nu = v["w_lambda"], v["w_nu"]
    wbar = v["w_level"]
    return [
        Condition("lambda > 0", "26-A", "scalar", scalar(lam)),
        Condition("nu > 0", "26-A", "scalar", scalar(nu)),
        Condition(
            "lambda - nu wbar^2 >= 0",
            "26-A",
            "scalar",
            scalar(lam - nu * wbar * wbar),
            strict=False,
        ),
    ]
