"""The saturated closed loop (4)-(5) read from a certificate, and one trajectory of it.

:func:`closed_loop_from_certificate` reads from a certificate (any method, valid or not: nothing
here trusts it) the closed loop

    x' = A(α) x + B(α) sat(K x),   A(α) = Σ α_i A_i,  B(α) = Σ α_i B_i,  α in Λ_N,

with the component-wise saturation sat(u_(j)) = sign(u_(j)) min(|u_(j)|, mu_0(j)) (no saturation
when the problem has none), and its barrier B = E(P(α), p).  :func:`integrate` integrates one
trajectory of it at a fixed α.

Non-smooth right-hand side.  sat(Kx) makes the vector field only piecewise affine (Lipschitz, so
solutions are unique) with switching surfaces K_(j) x = ±mu_0(j).  A Runge-Kutta step that
straddles a kink has an invalid error estimate, so the integration is split into *modes*: the
saturation pattern m_j in {-1, 0, +1} is frozen, which makes the field affine and analytic,
x' = (A + B diag(m = 0) K) x + B (m mu_0), and ``solve_ivp`` (DOP853, rtol 1e-10, atol 1e-12)
integrates it with terminal events at the surfaces through which the trajectory *leaves* the
mode's region (directional events, so the restart point on a surface does not re-fire).  At an
event the pattern of the crossed component switches to the region being entered and the
integration restarts from the event state.  Every step is therefore taken on a smooth field,
and the frozen field agrees with the true one on the mode's closed region, so the computed
solution is the true one up to the integrator's tolerance.  A double crossing within one step
(a graze: no sign change at the step ends) is caught when the dense grid samples it (the segment
is then cut at the bisected crossing); one that falls between grid points is shallower than the
curvature over one grid interval, and since sat is 1-Lipschitz its effect on x is bounded by
||B|| x depth x duration of the excursion, negligible at these tolerances.  A tangential touch can
make a restart fire again immediately; after a few zero-length segments the run takes one short
step on the true field with a small ``max_step`` and counts it in ``tangent_steps``.

The trajectory is sampled on the dense output of every segment (its steps plus a uniform grid),
and a non-terminal event records the first crossing x'Sx/s = 1.  A run stops early when x'Sx/s
reaches ``escape_level`` (default 100): it has left S for good.

Discrete time (issue 18).  For a certificate whose problem has ``time.kind: discrete``,
:func:`iterate` iterates the saturated map x(k+1) = A(α(k)) x(k) + B(α(k)) sat(K x(k))
exactly as written (float64, no integration error), with one α for all k or a schedule
α(k) (a switching-α attack): the trajectory's "times" are the step indices k = 0..steps.

References
----------
Lacerda & Silva, the polytopic closed loop (1)-(5) and the barrier (12).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from lmisafe.checking.certificate import Certificate, matrix
from lmisafe.errors import InputError, SolverFailure
from lmisafe.model.composite import CompositeFeedback
from lmisafe.model.loop import DynamicController, with_anti_windup
from lmisafe.model.problem import Problem
from lmisafe.model.sets import boundary_points

__all__ = [
    "ATOL",
    "RTOL",
    "ClosedLoop",
    "Trajectory",
    "closed_loop_from_certificate",
    "hold",
    "integrate",
    "integrate_law",
    "iterate",
]

RTOL = 1e-10
ATOL = 1e-12
MAX_SEGMENTS = 20000


# --------------------------------------------------------------------------- the closed loop


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """What a certificate says about the closed loop, read by keys (no verification).

    Attributes
    ----------
    problem : Problem
        The embedded problem (vertices, I, S, mu_0).
    K : ndarray
        The gain of (5) (``controller.K``, else the problem's given K).
    p : float
        Barrier level of (12).
    P : ndarray or None
        A common barrier matrix (Theorem 4, Corollary 5: ``barrier.P``).
    P_vertices : tuple of ndarray or None
        Theorem 3: the vertex matrices P_i of P(α) = Σ α_i P_i (``barrier.P_vertices``).
    V : ndarray or None
        Theorem 3: the OP1 (21) matrix, E(V, p) ⊆ ∩_i E(P_i, p) (``barrier.V``).
    G : ndarray or None
        The sector multiplier of Lemma 1 (``multipliers.G``); D_u of (8) uses K - G.
    method, objective : str
    law : CompositeFeedback or None
        ``hull-composite``: the nonlinear law u = sat(F(gamma*(x)) x) the certificate is
        about (:mod:`lmisafe.model.composite`); ``K`` then stacks the pieces' gains F_k
        (for the starts where saturation acts), no linear gain: integrate :attr:`controller`.
    W_pieces : tuple or None
        ``hull``: the pieces W_k of B = co{E(W_k^-1, 1)} (``barrier.W_pieces``); B is then
        no ellipsoid: use :meth:`boundary` and :meth:`levels`, not :meth:`barrier_matrix`.
        ``hull-vertex``: each piece is a tuple of N vertex matrices W_ki, and B(α) is the hull
        of the W_k(α) = Σ α_i W_ki (:meth:`hull_pieces`).
    """

    problem: Problem
    K: np.ndarray
    p: float
    P: np.ndarray | None = None
    P_vertices: tuple[np.ndarray, ...] | None = None
    V: np.ndarray | None = None
    G: np.ndarray | None = None
    method: str = ""
    objective: str = ""
    W_pieces: tuple[Any, ...] | None = None
    law: CompositeFeedback | None = None

    @property
    def controller(self) -> np.ndarray | CompositeFeedback:
        """What :func:`integrate` applies: the composite law, else the gain K."""
        return self.law if self.law is not None else self.K

    def vertex_alpha(self, i: int) -> np.ndarray:
        a = np.zeros(self.problem.N)
        a[i] = 1.0
        return a

    def system(self, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A(α), B(α) of (1)."""
        A = sum(a * Ai for a, Ai in zip(alpha, self.problem.A, strict=True))
        B = sum(a * Bi for a, Bi in zip(alpha, self.problem.B, strict=True))
        return np.asarray(A, dtype=float), np.asarray(B, dtype=float)

    def barrier_matrix(self, alpha: np.ndarray) -> np.ndarray:
        """P(α): the common P, or Σ α_i P_i for a Theorem 3 certificate."""
        if self.P is not None:
            return self.P
        assert self.P_vertices is not None
        return np.asarray(
            sum(a * Pi for a, Pi in zip(alpha, self.P_vertices, strict=True)), dtype=float
        )

    def boundary(self, alpha: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
        """``count`` points (count x n_x) on the boundary of B(α), evenly spread in its own
        coordinates (a hull: in its pieces', moved radially onto its gauge's boundary)."""
        if self.W_pieces is not None:
            from lmisafe.model.hull_sets import hull_boundary_points

            return hull_boundary_points(self.hull_pieces(alpha), count, rng)
        return boundary_points(self.barrier_matrix(alpha), self.p, count, rng)

    def worst_starts(self, alpha: np.ndarray) -> list[tuple[str, np.ndarray]]:
        """Worst-case points of the boundary of B(α) (issue 31), both signs of each: the
        maximiser of |K_j x| for every input j (where saturation acts hardest), of |x_k| for
        every state k, of f'x for every face of the safe set, and of x'Sx/s (where B comes
        closest to leaving S, or touches it).  A hull's are its best piece's
        (:func:`~lmisafe.model.hull_sets.hull_critical_points`)."""
        prob = self.problem
        n, m = prob.n_x, prob.n_set  # the sets live on the first n_set coordinates
        rows = [np.asarray(self.K, dtype=float), np.eye(n)]  # a law: every piece's gain rows
        pieces = 1 if self.law is None else self.law.pieces
        words = [
            f"max |{sig.name}|" + (f" (piece {k + 1})" if pieces > 1 else "")
            for k in range(pieces)
            for sig in prob.inputs
        ] + [f"max |{sig.name}|" for sig in prob.states]
        if prob.safe_faces is not None:
            F, _g = prob.safe_faces.inequalities()
            rows.append(np.hstack([np.asarray(F, dtype=float), np.zeros((len(F), n - m))]))
            words += [f"safe face {k + 1}" for k in range(len(F))]
        dirs = np.vstack(rows)
        M = None
        if prob.S_given:
            M = np.zeros((n, n))
            M[:m, :m] = prob.S / prob.s
        try:
            if self.W_pieces is not None:
                from lmisafe.model.hull_sets import hull_critical_points

                pts = hull_critical_points(self.hull_pieces(alpha), dirs, M)
            else:
                from lmisafe.model.sets import critical_points

                pts = critical_points(self.barrier_matrix(alpha), self.p, dirs, M)
        except np.linalg.LinAlgError:  # not a positive definite barrier: nothing to aim at
            return []
        return [(words[int(k)] if k.isdigit() else "closest to leaving S", x) for k, x in pts]

    def hull_pieces(self, alpha: np.ndarray) -> list[np.ndarray]:
        """The pieces W_k(α) of a hull barrier at α (common pieces: the W_k themselves)."""
        assert self.W_pieces is not None
        return [
            Wk
            if isinstance(Wk, np.ndarray)
            else np.asarray(sum(a * Wi for a, Wi in zip(alpha, Wk, strict=True)), dtype=float)
            for Wk in self.W_pieces
        ]

    def levels(self, alpha: np.ndarray, X: np.ndarray) -> np.ndarray:
        """The barrier's level at the rows of ``X`` (1 on the boundary of B(α)): x'P(α)x/p,
        or for a hull the gauge V (its maximum exact, ``hull_sets.hull_levels``)."""
        if self.W_pieces is not None:
            from lmisafe.model.hull_sets import hull_levels

            return hull_levels(X, self.hull_pieces(alpha))
        return np.einsum("ij,jk,ik->i", X, self.barrier_matrix(alpha) / self.p, X)


def _spd(M: np.ndarray, source: str, path: str) -> np.ndarray:
    M = (M + M.T) / 2
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        raise InputError(
            "",
            source=source,
            field=path,
            expected="a positive definite matrix (an ellipsoid to start from)",
            found="a matrix that is not positive definite",
        ) from None
    return M


def _designed_controller(c: Certificate, prob: Problem) -> tuple[Problem, Any, Any] | None:
    """For a method that designs a dynamic controller (its certificate fields include
    ``controller.Ac``, which verify then checks; :mod:`lmisafe.methods.__init__`'s
    registry says so): the problem of the loop that controller makes (zeta = (x, xc), the
    sets on x), its gain K~ and the barrier P from its blocks; None otherwise."""
    from lmisafe.methods import get_method

    method = get_method(c.method, c.source)
    declared = {f.path for f in method.fields_for(c.formulation).values()}
    if "controller.Ac" not in declared or prob.loop is None:
        return None
    n, nu, ny = prob.n_x, prob.n_u, prob.loop.n_y  # a full-order controller: n_c = n_x
    get = c.matrix
    dyn = DynamicController(
        get("controller.Ac", (n, n)),
        get("controller.Bc", (n, ny)),
        get("controller.Cc", (nu, n)),
        get("controller.Dc", (nu, ny)),
    )
    Ec = get("controller.Ec", (n, nu)) if "controller.Ec" in declared else None
    loop = replace(prob.loop, dynamic=dyn, Ec=Ec, K_output=None)
    As, Bs = loop.vertices()
    P11, P12, P22 = (get(f"barrier.{k}", (n, n)) for k in ("P11", "P12", "P22"))
    P = np.block([[P11, P12], [P12.T, P22]])
    return prob.with_changes(A=tuple(As), B=tuple(Bs), K=loop.gain(), loop=loop), loop.gain(), P


def closed_loop_from_certificate(
    cert: Mapping[str, Any] | Certificate, source: str = "<certificate>"
) -> ClosedLoop:
    """Read the closed loop and its barrier from a certificate mapping, without verifying it.

    Supports ``barrier.P`` (Theorem 4, Corollary 5), ``barrier.P_vertices`` with the
    optional ``barrier.V`` (Theorem 3) and ``barrier.W_pieces`` (``hull``).

    Raises
    ------
    InputError
        Missing keys, wrong shapes, non-finite numbers, or a barrier matrix that is not
        positive definite (exit 2).
    """
    c = cert if isinstance(cert, Certificate) else Certificate(dict(cert), source)
    source = c.source
    if c.kind == "infeasibility":  # say what the file is, not which key it lacks (issue 31)
        raise InputError(
            "",
            source=source,
            field="kind",
            expected="a barrier certificate (a controller K and a barrier) to simulate or plot",
            found="an infeasibility certificate: a Farkas proof that no barrier exists for its "
            "problem (lmisafe verify checks it; it holds no controller)",
        )
    prob = c.embedded_problem()
    ctl = c.section("controller")
    designed = _designed_controller(c, prob)
    if designed is not None:  # a designed dynamic controller: the loop it makes
        prob, K_loop, P_loop = designed
    n, nu = prob.n_x, prob.n_u
    Fs: list[np.ndarray] | None = None
    if designed is not None:
        K = K_loop
    elif "F_pieces" in ctl:  # hull-composite: the law is built below, with the pieces;
        # K then stacks the piece gains (the directions of the worst starts)
        Fs = [
            matrix(m, (nu, n), source, f"controller.F_pieces[{k}]")
            for k, m in enumerate(_list(ctl["F_pieces"], source, "controller.F_pieces"))
        ]
        K = np.vstack(Fs)
    elif "K" in ctl:
        K = c.matrix("controller.K", (nu, n))
    elif prob.K is not None:
        K = prob.K
    else:
        raise InputError(
            "", source=source, field="controller.K", expected=f"a gain ({nu}, {n})", found="none"
        )
    if prob.structure == "anti-windup":  # the designed gain, inserted in the loop (model.loop);
        # verify checks E_aw only for this structure: elsewhere a stray key is not read
        E = c.matrix("controller.E_aw", (n, nu))
        pairs = [with_anti_windup(A, B, K, E) for A, B in zip(prob.A, prob.B, strict=True)]
        prob = prob.with_changes(A=tuple(a for a, _ in pairs), B=tuple(b for _, b in pairs))
    bar = c.section("barrier")
    p = c.number("barrier.p")
    if p <= 0:
        raise InputError("", source=source, field="barrier.p", expected="p > 0", found=f"{p:g}")
    P = Pv = V = Wp = None
    if designed is not None:
        P = _spd(P_loop, source, "barrier.P11/P12/P22")
    # the barrier the verifier checks: W_vertices where the method has them (dt-dilated,
    # pd-dilated), whatever other keys the file carries (a stray barrier.P is not checked)
    if P is not None:
        pass
    elif "P" in bar and "W_vertices" not in bar and "W_pieces" not in bar:
        P = _spd(c.matrix("barrier.P", (n, n)), source, "barrier.P")
    elif "P_vertices" in bar or "W_vertices" in bar:
        # the verifier checks W_vertices where a method has them (dt-dilated, pd-dilated:
        # their P_vertices is an informational copy): P_i = W_i^-1 from the checked numbers
        key = "W_vertices" if "W_vertices" in bar else "P_vertices"
        raw_pv = bar[key]
        if not isinstance(raw_pv, list) or len(raw_pv) != prob.N:
            raise InputError(
                "",
                source=source,
                field=f"barrier.{key}",
                expected=f"a list of {prob.N} matrices (one per vertex)",
                found=type(raw_pv).__name__
                + (f" of length {len(raw_pv)}" if isinstance(raw_pv, list) else ""),
            )
        Pv = tuple(
            _spd(matrix(m, (n, n), source, f"barrier.{key}[{i}]"), source, f"barrier.{key}")
            for i, m in enumerate(raw_pv)
        )
        if key == "W_vertices":
            Pv = tuple(np.linalg.inv((W + W.T) / 2) for W in Pv)
        if "V" in bar:
            V = _spd(c.matrix("barrier.V", (n, n)), source, "barrier.V")
    elif "W_pieces" in bar:
        raw_w = bar["W_pieces"]
        if not isinstance(raw_w, list) or not raw_w:
            raise InputError(
                "",
                source=source,
                field="barrier.W_pieces",
                expected="a non-empty list of matrices (one per piece)",
                found=type(raw_w).__name__,
            )

        def piece(m: Any, path: str) -> Any:
            nested = isinstance(m, list) and m and isinstance(m[0], list) and m[0]
            if nested and isinstance(m[0][0], list):  # hull-vertex: one matrix per vertex
                if len(m) != prob.N:
                    raise InputError(
                        "",
                        source=source,
                        field=path,
                        expected=f"{prob.N} matrices (one per vertex)",
                        found=f"{len(m)}",
                    )
                return tuple(piece(mi, f"{path}[{i}]") for i, mi in enumerate(m))
            return _spd(matrix(m, (n, n), source, path), source, path)

        Wp = tuple(piece(m, f"barrier.W_pieces[{k}]") for k, m in enumerate(raw_w))
    else:
        raise InputError(
            "",
            source=source,
            field="barrier",
            expected="barrier.P, barrier.P_vertices or barrier.W_pieces",
            found="neither",
        )
    law = None
    if Fs is not None:
        if Wp is None or len(Wp) != len(Fs):
            raise InputError(
                "",
                source=source,
                field="controller.F_pieces",
                expected="one gain per piece of barrier.W_pieces"
                + (f" ({len(Wp)} pieces)" if Wp is not None else " (none found)"),
                found=f"{len(Fs)} gains",
            )
        law = CompositeFeedback.of(Wp, Fs)
    G = None
    mult, var = c.section("multipliers"), c.section("variables")
    if "Z" in mult and "X_slack" in var and "W_vertices" in bar:
        # dt-dilated: G = Z X^-1 from the checked Z and X (multipliers.G is a copy)
        X = c.matrix("variables.X_slack", (n, n))
        G = np.linalg.solve(X.T, c.matrix("multipliers.Z", (nu, n)).T).T
    elif "G" in mult:
        G = c.matrix("multipliers.G", (nu, n))
    return ClosedLoop(
        problem=prob,
        K=K,
        p=p,
        P=P,
        P_vertices=Pv,
        V=V,
        G=G,
        method=str(c.document.get("method", "")),
        objective=c.objective,
        W_pieces=Wp,
        law=law,
    )


def _list(raw: Any, source: str, path: str) -> list[Any]:
    if not isinstance(raw, list) or not raw:
        raise InputError(
            "", source=source, field=path, expected="a non-empty list", found=type(raw).__name__
        )
    return raw


# --------------------------------------------------------------------------- one trajectory


@dataclass
class Trajectory:
    """One integrated trajectory: times, states (len(t) x n_x) and run statistics."""

    t: np.ndarray
    x: np.ndarray
    saturated_time: float
    exit_time: float | None
    escaped: bool
    segments: int
    tangent_steps: int
    #: Indices (into ``t``, ``x``) of the sampling instants of a sampled-data run (``hold``).
    samples: np.ndarray | None = None


def _mode_of(z: np.ndarray, mu: np.ndarray) -> np.ndarray:
    return np.where(z > mu, 1, np.where(z < -mu, -1, 0))


def _frozen_field(
    A: np.ndarray, B: np.ndarray, K: np.ndarray, mu: np.ndarray, mode: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """x' = F x + c with the saturation pattern ``mode`` frozen."""
    lin = (mode == 0).astype(float)
    F = A + B @ (lin[:, None] * K)
    c = B @ (mode * np.where(mode != 0, mu, 0.0))
    return F, c


def _events(
    K: np.ndarray, mu: np.ndarray, mode: np.ndarray, Sn: np.ndarray, escape: float
) -> tuple[list[Callable[..., float]], list[tuple[int, int] | None]]:
    """Terminal leaving-events of the mode's region (with the pattern entered), the escape
    event (terminal) and the crossing of the safe level 1 (not terminal)."""
    evs: list[Callable[..., float]] = []
    targets: list[tuple[int, int] | None] = []

    def make(j: int, offset: float, direction: int) -> Callable[..., float]:
        def g(_t: float, x: np.ndarray) -> float:
            return float(K[j] @ x - offset)

        g.terminal = True  # type: ignore[attr-defined]
        g.direction = direction  # type: ignore[attr-defined]
        return g

    for j, m in enumerate(mode):
        if not np.isfinite(mu[j]):  # no saturation on this input: no switching surface
            continue
        if m == 0:
            evs += [make(j, mu[j], +1), make(j, -mu[j], -1)]
            targets += [(j, 1), (j, -1)]
        elif m == 1:
            evs.append(make(j, mu[j], -1))
            targets.append((j, 0))
        else:
            evs.append(make(j, -mu[j], +1))
            targets.append((j, 0))

    return [*evs, *_safe_events(Sn, escape)], [*targets, None, None]


def _safe_events(Sn: np.ndarray, escape: float) -> list[Callable[..., float]]:
    """The escape event x'Sn x = ``escape`` (terminal) and the first crossing of the safe
    level x'Sn x = 1 (not terminal), both upwards."""

    def esc(_t: float, x: np.ndarray) -> float:
        return float(x @ Sn @ x - escape)

    esc.terminal = True  # type: ignore[attr-defined]
    esc.direction = 1  # type: ignore[attr-defined]

    def cross(_t: float, x: np.ndarray) -> float:
        return float(x @ Sn @ x - 1.0)

    cross.terminal = False  # type: ignore[attr-defined]
    cross.direction = 1  # type: ignore[attr-defined]
    return [esc, cross]


def _first_excursion(
    dense: Callable[[float], np.ndarray],
    tt: np.ndarray,
    X: np.ndarray,
    K: np.ndarray,
    mu: np.ndarray,
    mode: np.ndarray,
) -> tuple[float, tuple[int, int]] | None:
    """The first time the sampled trajectory leaves the frozen mode's region (beyond a
    relative 1e-9), located by bisection on the dense output, and the pattern it enters."""
    from scipy.optimize import brentq

    Z = X @ K.T
    tol = 1e-9 * np.maximum(np.where(np.isfinite(mu), mu, 1.0), 1.0)
    best: tuple[float, tuple[int, int]] | None = None
    for j, m in enumerate(mode):
        if not np.isfinite(mu[j]):
            continue
        z = Z[:, j]
        sides: list[tuple[np.ndarray, float, int]] = []
        if m == 0:
            sides = [(z - mu[j], mu[j], 1), (-mu[j] - z, -mu[j], -1)]
        else:
            sides = [(m * (m * mu[j] - z), m * mu[j], 0)]
        for g, level, enter in sides:
            bad = np.nonzero(g > tol[j])[0]
            if not len(bad) or bad[0] == 0:
                continue
            k = int(bad[0])
            a, b = float(tt[k - 1]), float(tt[k])
            fa = float(K[j] @ dense(a) - level)
            fb = float(K[j] @ dense(b) - level)
            if fa * fb < 0:
                t_root = float(
                    brentq(lambda tau, c=K[j], lv=level: float(c @ dense(tau) - lv), a, b)
                )
            else:
                t_root = a
            if best is None or t_root < best[0]:
                best = (t_root, (j, enter))
    return best


def integrate(
    A: np.ndarray,
    B: np.ndarray,
    K: np.ndarray | CompositeFeedback,
    u_max: np.ndarray | None,
    x0: np.ndarray,
    t_final: float,
    Sn: np.ndarray,
    *,
    escape_level: float = 100.0,
    rtol: float = RTOL,
    atol: float = ATOL,
) -> Trajectory:
    """Integrate x' = A x + B sat(K x) from x0 over [0, t_final], mode by mode.

    Parameters
    ----------
    A, B, K : ndarray
        The system at one α and the gain (a :class:`CompositeFeedback`: its law, by
        :func:`integrate_law`).
    u_max : ndarray or None
        mu_0(j); ``None`` means no saturation (x' = (A + B K) x).
    Sn : ndarray
        S / s: the safe set is {x'Sn x <= 1}; used for the escape and crossing events.

    Returns
    -------
    Trajectory
        Dense samples of every segment, the saturated time and the first exit time from S.
    """
    from scipy.integrate import solve_ivp

    if isinstance(K, CompositeFeedback):
        return integrate_law(
            A, B, K, u_max, x0, t_final, Sn, escape_level=escape_level, rtol=rtol, atol=atol
        )
    nu = K.shape[0]
    mu = np.full(nu, np.inf) if u_max is None else np.asarray(u_max, dtype=float)
    x = np.asarray(x0, dtype=float).copy()
    t = 0.0
    mode = _mode_of(K @ x, mu)
    ts: list[np.ndarray] = [np.array([0.0])]
    xs: list[np.ndarray] = [x[None, :]]
    sat_time = 0.0
    exit_time: float | None = 0.0 if x @ Sn @ x > 1.0 else None
    escaped = False
    segments = 0
    tangent = 0
    idle = 0
    tiny = 1e-12 * max(1.0, t_final)
    while t < t_final and not escaped:
        segments += 1
        if segments > MAX_SEGMENTS:
            raise SolverFailure(
                f"more than {MAX_SEGMENTS} saturation switches in one run (from x0 = "
                f"{np.array2string(np.asarray(x0), precision=6)}); the trajectory chatters"
            )
        if idle > 4:  # tangential touches: one short step on the true (kinked) field
            tangent += 1
            idle = 0
            dt = min(1e-6 * max(1.0, t_final), t_final - t)

            def true_field(_t: float, y: np.ndarray) -> np.ndarray:
                u = K @ y
                return A @ y + B @ np.clip(u, -mu, mu)

            sol = solve_ivp(
                true_field, (t, t + dt), x, method="DOP853", rtol=rtol, atol=atol, max_step=dt / 8
            )
            if not sol.success:
                raise SolverFailure(f"integration failed: {sol.message}")
            x = sol.y[:, -1]
            if mode.any():
                sat_time += dt
            t = t + dt
            ts.append(sol.t[1:])
            xs.append(sol.y[:, 1:].T)
            mode = _mode_of(K @ x, mu)
            continue
        F, c = _frozen_field(A, B, K, mu, mode)
        evs, targets = _events(K, mu, mode, Sn, escape_level)
        sol = solve_ivp(
            lambda _t, y, F=F, c=c: F @ y + c,
            (t, t_final),
            x,
            method="DOP853",
            rtol=rtol,
            atol=atol,
            events=evs,
            dense_output=True,
        )
        if sol.status < 0:
            raise SolverFailure(f"integration failed: {sol.message}")
        t_end = float(sol.t[-1])
        grid = np.linspace(t, t_end, max(8, 4 * len(sol.t)))
        tt = np.unique(np.concatenate([sol.t, grid]))
        X = sol.sol(tt).T if len(tt) > 1 else x[None, :]
        # A double crossing inside one step has no sign change at the step ends, so the
        # directional events miss it; the dense grid catches any excursion it samples.
        graze = _first_excursion(sol.sol, tt, X, K, mu, mode)
        switched: list[tuple[int, int]] = []
        if graze is not None:
            t_end, switched = graze[0], [graze[1]]
            keep = tt < t_end
            tt = np.append(tt[keep], t_end)
            X = np.vstack([X[keep], sol.sol(t_end)[None, :]])
        ts.append(tt[1:])
        xs.append(X[1:])
        cross_t = [tc for tc in sol.t_events[-1] if tc <= t_end]
        if exit_time is None and cross_t:
            exit_time = float(cross_t[0])
        if mode.any():
            sat_time += t_end - t
        idle = idle + 1 if t_end - t <= tiny else 0
        x = X[-1].copy()
        t = t_end
        if graze is None and sol.status == 1:  # a terminal event
            if len(sol.t_events[-2]):
                escaped = True
                break
            switched = [
                tgt
                for k, tgt in enumerate(targets)
                if tgt is not None and len(sol.t_events[k]) and sol.t_events[k][-1] >= t_end - tiny
            ]
        if switched:
            z = K @ x
            on = np.abs(np.abs(z) - mu) <= 1e-9 * np.maximum(mu, 1.0)
            new = np.where(on, mode, _mode_of(z, mu))
            for j, m in switched:
                new[j] = m
            mode = new
    return Trajectory(
        t=np.concatenate(ts),
        x=np.concatenate(xs),
        saturated_time=sat_time,
        exit_time=exit_time,
        escaped=escaped,
        segments=segments,
        tangent_steps=tangent,
    )


#: The composite law's integration tolerances at most this tight: its gamma*(x) is accurate
#: to ~1e-9 in V (:func:`lmisafe.model.hull_sets.hull_gauge`), so a tighter rtol only
#: shrinks the steps.
LAW_RTOL, LAW_ATOL = 1e-8, 1e-10


def integrate_law(
    A: np.ndarray,
    B: np.ndarray,
    law: CompositeFeedback,
    u_max: np.ndarray | None,
    x0: np.ndarray,
    t_final: float,
    Sn: np.ndarray,
    *,
    escape_level: float = 100.0,
    rtol: float = RTOL,
    atol: float = ATOL,
) -> Trajectory:
    """Integrate x' = A x + B sat(u(x)) for Hu & Lin's composite law u (``hull-composite``)
    from x0 over [0, t_final].

    The law is evaluated as a controller would at every right-hand side evaluation (gamma*
    warm-started from the previous evaluation).  It is continuous but only piecewise
    smooth (saturation, and the pieces entering and leaving gamma*'s support), with no
    surfaces known in closed form, so the run is one DOP853 integration on the true field
    (``rtol``, ``atol`` at least :data:`LAW_RTOL`, :data:`LAW_ATOL`; the step control rejects
    the steps across a kink), with the escape event (terminal) and the first crossing of
    x'Sx/s = 1."""
    from scipy.integrate import solve_ivp

    mu = np.full(law.n_u, np.inf) if u_max is None else np.asarray(u_max, dtype=float)
    last: list[np.ndarray | None] = [None]
    calls = [0]

    def field(_t: float, y: np.ndarray) -> np.ndarray:
        calls[0] += 1
        u, last[0] = law.evaluate(y, last[0])
        return A @ y + B @ np.clip(u, -mu, mu)

    x = np.asarray(x0, dtype=float).copy()
    sol = solve_ivp(
        field,
        (0.0, t_final),
        x,
        method="DOP853",
        rtol=max(rtol, LAW_RTOL),
        atol=max(atol, LAW_ATOL),
        events=_safe_events(Sn, escape_level),
        dense_output=True,
    )
    if sol.status < 0:
        raise SolverFailure(f"integration failed: {sol.message}")
    t_end = float(sol.t[-1])
    tt = np.unique(np.concatenate([sol.t, np.linspace(0.0, t_end, max(8, 4 * len(sol.t)))]))
    X = sol.sol(tt).T
    g: np.ndarray | None = None
    saturated = np.zeros(len(tt), dtype=bool)
    for r, xr in enumerate(X):
        u, g = law.evaluate(xr, g)
        saturated[r] = bool(np.any(np.abs(u) > mu))
    sat_time = float(np.sum(np.diff(tt) * saturated[:-1]))
    exit_time: float | None = 0.0 if x @ Sn @ x > 1.0 else None
    if exit_time is None and len(sol.t_events[1]):
        exit_time = float(sol.t_events[1][0])
    return Trajectory(
        t=tt,
        x=X,
        saturated_time=sat_time,
        exit_time=exit_time,
        escaped=bool(len(sol.t_events[0])),
        segments=1,
        tangent_steps=0,
    )


def iterate(
    systems: Sequence[tuple[np.ndarray, np.ndarray]] | Callable[[int, np.ndarray], Any],
    K: np.ndarray,
    u_max: np.ndarray | None,
    x0: np.ndarray,
    steps: int,
    Sn: np.ndarray,
    *,
    escape_level: float = 100.0,
) -> Trajectory:
    """Iterate x(k+1) = A_k x(k) + B_k sat(K x(k)) for k = 0..steps-1 (discrete time).

    Parameters
    ----------
    systems : sequence of (A, B), or callable
        (A_k, B_k) is ``systems[k % len(systems)]`` (one pair: a constant α); a callable
        ``systems(k, x)`` returns (A_k, B_k) from the step and the current state (an
        adversary that switches α by looking at x).
    u_max : ndarray or None
        mu_0(j); ``None`` means no saturation.
    Sn : ndarray
        S / s: the run stops when x'Sn x reaches ``escape_level`` (left S for good).

    Returns
    -------
    Trajectory
        ``t`` the step indices, ``x`` the states, ``saturated_time`` the number of steps with
        some input saturated, ``exit_time`` the first step with x'Sn x > 1, ``segments`` the
        number of steps taken.
    """
    nu = K.shape[0]
    mu = np.full(nu, np.inf) if u_max is None else np.asarray(u_max, dtype=float)
    x = np.asarray(x0, dtype=float).copy()
    xs = [x]
    saturated = 0
    exit_time: float | None = 0.0 if x @ Sn @ x > 1.0 else None
    escaped = False
    for k in range(steps):
        A, B = systems(k, x) if callable(systems) else systems[k % len(systems)]
        u = K @ x
        v = np.clip(u, -mu, mu)
        saturated += bool(np.any(v != u))
        x = A @ x + B @ v
        xs.append(x)
        level = float(x @ Sn @ x)
        if exit_time is None and level > 1.0:
            exit_time = float(k + 1)
        if not np.isfinite(level) or level >= escape_level:
            escaped = True
            break
    X = np.array(xs)
    return Trajectory(
        t=np.arange(len(X), dtype=float),
        x=X,
        saturated_time=float(saturated),
        exit_time=exit_time,
        escaped=escaped,
        segments=len(X) - 1,
        tangent_steps=0,
    )


#: Sub-steps per hold period of :func:`hold` (the grid on which x'Sx/s is sampled).
HOLD_SUBSTEPS = 200


_HOLD_CACHE: dict[tuple[bytes, bytes, tuple[int, ...], float, int], list[np.ndarray]] = {}


def _hold_steps(A: np.ndarray, B: np.ndarray, step: float, substeps: int) -> list[np.ndarray]:
    """[Phi, Gamma](i T / substeps), i = 1..substeps (cached per system: one campaign runs
    many initial points at each alpha)."""
    key = (A.tobytes(), B.tobytes(), B.shape, float(step), int(substeps))
    if key not in _HOLD_CACHE:
        from scipy.linalg import expm

        n, nu = B.shape
        Maug = np.zeros((n + nu, n + nu))
        Maug[:n, :n], Maug[:n, n:] = A, B
        if len(_HOLD_CACHE) > 64:
            _HOLD_CACHE.clear()
        _HOLD_CACHE[key] = [expm(Maug * (step * i / substeps))[:n] for i in range(1, substeps + 1)]
    return _HOLD_CACHE[key]


def hold(
    A: np.ndarray,
    B: np.ndarray,
    K: np.ndarray,
    u_max: np.ndarray | None,
    x0: np.ndarray,
    step: float,
    periods: int,
    Sn: np.ndarray,
    *,
    substeps: int = HOLD_SUBSTEPS,
    escape_level: float = 100.0,
) -> Trajectory:
    """The continuous plant x' = A x + B u with u = sat(K x(kT)) held over each period T
    (a sampled-and-held controller, ``time.kind: sampled``), at ``substeps`` equally spaced
    times per period.

    Between samples the input is constant, so the flow is linear and is integrated exactly
    (to float64 rounding) by the augmented exponential: x(kT + tau) = Phi(tau) x_k +
    Gamma(tau) u_k, [[Phi, Gamma], [0, I]] = expm([[A, B], [0, 0]] tau) (scipy), tau =
    i T / substeps; no step-size control is needed and nothing between grid points is
    interpolated (x'Sx/s between two grid points differs from the grid's by at most
    O((T/substeps)^2) relative).  ``samples`` are the indices of the instants kT.
    """
    nu = B.shape[1]
    mu = np.full(nu, np.inf) if u_max is None else np.asarray(u_max, dtype=float)
    steps = _hold_steps(np.asarray(A, dtype=float), np.asarray(B, dtype=float), step, substeps)
    x = np.asarray(x0, dtype=float).copy()
    xs, ts, idx = [x], [0.0], [0]
    saturated = 0
    exit_time: float | None = 0.0 if x @ Sn @ x > 1.0 else None
    escaped = False
    for k in range(periods):
        u = K @ x
        v = np.clip(u, -mu, mu)
        saturated += bool(np.any(v != u))
        z = np.concatenate([x, v])
        for i, X in enumerate(steps, start=1):
            y = X @ z
            xs.append(y)
            ts.append(k * step + step * i / substeps)
            level = float(y @ Sn @ y)
            if exit_time is None and level > 1.0:
                exit_time = ts[-1]
            if not np.isfinite(level) or level >= escape_level:
                escaped = True
                break
        if escaped:
            break
        x = xs[-1]
        idx.append(len(xs) - 1)
    return Trajectory(
        t=np.array(ts),
        x=np.array(xs),
        saturated_time=float(saturated) * step,
        exit_time=exit_time,
        escaped=escaped,
        segments=len(idx) - 1,
        tangent_steps=0,
        samples=np.array(idx),
    )


#: A disturbance law for :func:`integrate_disturbed`: (t, x) -> w(t, x).
Disturbance = Callable[[float, np.ndarray], np.ndarray]


def integrate_disturbed(
    A: np.ndarray,
    B: np.ndarray,
    E: np.ndarray,
    K: np.ndarray,
    u_max: np.ndarray | None,
    x0: np.ndarray,
    t_final: float,
    w: Disturbance,
    *,
    breaks: Sequence[float] = (),
) -> Trajectory:
    """x' = A x + B sat(K x) + E w(t, x) from x0 over [0, t_final] (issue 29's adversarial
    disturbances), with ``solve_ivp`` (LSODA: a high gain K makes the loop stiff; rtol 1e-8,
    atol 1e-10) on each interval
    between ``breaks`` (the instants where an open-loop w switches, so that no step straddles
    them) and the dense output on a uniform grid of each interval.  The field is not
    piecewise linear (a feedback w such as the direction of E'Px), so it is not integrated
    mode by mode like :func:`integrate`; the statistics are read on the samples."""
    from scipy.integrate import solve_ivp

    mu = None if u_max is None else np.asarray(u_max, dtype=float)

    def field(t: float, y: np.ndarray) -> np.ndarray:
        u = K @ y
        v = u if mu is None else np.clip(u, -mu, mu)
        return A @ y + B @ v + E @ w(t, y)

    cuts = sorted({0.0, float(t_final), *(b for b in breaks if 0.0 < b < t_final)})
    ts, xs = [np.array([0.0])], [np.asarray(x0, dtype=float)[None, :]]
    y = np.asarray(x0, dtype=float)
    sat_time = 0.0
    for a, b in itertools.pairwise(cuts):
        sol = solve_ivp(field, (a, b), y, method="LSODA", rtol=1e-8, atol=1e-10, dense_output=True)
        if not sol.success:
            raise SolverFailure(f"integration failed at t = {a:g}: {sol.message}")
        grid = np.linspace(a, b, 200)[1:]
        X = sol.sol(grid).T
        ts.append(grid)
        xs.append(X)
        if mu is not None:
            sat_time += float(np.mean(np.any(np.abs(X @ K.T) > mu, axis=1))) * (b - a)
        y = sol.y[:, -1]
    t = np.concatenate(ts)
    x = np.vstack(xs)
    return Trajectory(t, x, sat_time, None, False, len(cuts) - 1, 0)


def iterate_disturbed(
    A: np.ndarray,
    B: np.ndarray,
    E: np.ndarray,
    K: np.ndarray,
    u_max: np.ndarray | None,
    x0: np.ndarray,
    steps: int,
    w: Disturbance,
) -> Trajectory:
    """x(k+1) = A x(k) + B sat(K x(k)) + E w(k, x(k)) for ``steps`` steps (issue 29's
    adversarial disturbances in discrete time; exact in float64 like :func:`iterate`)."""
    mu = None if u_max is None else np.asarray(u_max, dtype=float)
    xs = [np.asarray(x0, dtype=float)]
    saturated = 0
    for k in range(steps):
        x = xs[-1]
        u = K @ x
        v = u if mu is None else np.clip(u, -mu, mu)
        saturated += int(mu is not None and bool(np.any(np.abs(u) > mu)))
        xs.append(A @ x + B @ v + E @ w(float(k), x))
    return Trajectory(
        np.arange(steps + 1, dtype=float), np.array(xs), float(saturated), None, False, 1, 0
    )
