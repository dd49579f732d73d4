"""The convex hull of centred ellipsoids, B = co{E(W_k^-1, 1), k = 1..J}, and its gauge.

Hu & Lin's convex hull function (composite quadratic function) is

    V(x) = min over gamma in the simplex of x' Q(gamma)^-1 x,  Q(gamma) = sum_k gamma_k W_k,

convex, homogeneous of degree 2, and B = {x : V(x) <= 1} = union over gamma of
E(Q(gamma)^-1, 1) (Hu & Lin 2003, Theorem 1).  The map gamma -> x'Q(gamma)^-1 x is convex on
the simplex, with partial derivatives -xi'W_k xi, xi = Q(gamma)^-1 x; a minimizer gamma*
satisfies xi'W_k xi <= V(x) for every k, with equality where gamma*_k > 0.

Size.  B is star-shaped about 0 with radius r(d) = V(d)^-1/2 along a unit vector d, so
vol(B) = vol(unit ball) * E[r(d)^n] over uniform d; :func:`hull_volume_estimate` samples it
(an *estimate*, returned with its standard error; the volume of a hull has no closed form).

numpy and scipy only; no solver of the design.

References
----------
T. Hu and Z. Lin, "Composite quadratic Lyapunov functions for constrained control systems",
IEEE TAC 48(3):440-450, 2003.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from math import gamma as _gamma
from math import pi

import numpy as np

__all__ = [
    "batch_gauge",
    "hull_boundary_points",
    "hull_critical_points",
    "hull_gauge",
    "hull_levels",
    "hull_outline_2d",
    "hull_volume_estimate",
    "intersection_volume_estimate",
]


#: :func:`hull_gauge`'s optimality tolerance (relative) and its iterations at most; above
#: this relative gap at the end, SLSQP continues from the Newton method's point; the line
#: search's halvings.
GAUGE_TOL = 1e-13
GAUGE_ITERATIONS = 60
GAUGE_FALLBACK_GAP = 1e-8
BACKTRACK = 16


def hull_gauge(
    x: np.ndarray, Ws: Sequence[np.ndarray], start: np.ndarray | None = None
) -> tuple[float, np.ndarray]:
    """(V(x), gamma*): Hu & Lin's convex hull function of the W_k at x and a minimizer.

    An active-set Newton method on the simplex, from the best vertex (or from ``start``, a
    warm start: the previous sample's gamma* along a trajectory).  With xi = Q(gamma)^-1 x,
    the gradient is -q, q_k = xi'W_k xi, and the Hessian 2 v'Q^-1 v (v_k = W_k xi; of rank
    at most n_x, so the Newton system on the free pieces is solved by least squares, with
    sum d = 0; a piece at zero pushed negative leaves the free set).  A step is cut at the
    simplex's boundary and halved until V decreases; when the Newton step cannot, the
    Frank-Wolfe step towards the piece of largest q_k does (its slope is V - max_k q_k < 0
    away from the optimum).  It stops at the optimality conditions, max_k q_k - V <=
    GAUGE_TOL V, or when V stops decreasing: the gap max_k q_k - V bounds the error of V
    (V >= 2 xi'x - max_k q_k by duality), at most 1.6e-9 relative on 3000 random points
    of Example 1's four pieces.  Where the gap is still above GAUGE_FALLBACK_GAP (the
    support has more pieces than n_x, where the Newton system is singular and progress
    slow: 0.2-1.6 % of random points for n_x >= 3, J >= 6 in a review), SLSQP continues
    from that point.  It is :func:`batch_gauge` on one row: about 0.2 ms per point on
    Example 1, cold or warm (SLSQP alone: 2.2 ms); never worse than the best single piece
    (not a proof: the tests and plots use it, and the controller's law:
    :mod:`lmisafe.model.composite`)."""
    x = np.asarray(x, dtype=float)
    J = len(Ws)
    if J == 1 or not np.any(x):
        return float(x @ np.linalg.solve(Ws[0], x)), np.eye(J)[0]
    W = np.stack([np.asarray(Wk, dtype=float) for Wk in Ws])
    G0 = None
    if start is not None:
        g = np.clip(np.asarray(start, dtype=float), 0.0, None)
        G0 = (g / g.sum())[None, :]
    G, xi, gap = batch_gauge(W, x[None, :], G0)
    g, V = G[0], float(x @ xi[0])
    if gap[0] > GAUGE_FALLBACK_GAP:  # not converged (a support larger than n_x makes
        # the Newton system singular): SLSQP from here, keeping the better point
        V, g = _slsqp_gauge(x, W, g, V)
    return V, g


def _slsqp_gauge(
    x: np.ndarray, W: np.ndarray, g0: np.ndarray, V0: float
) -> tuple[float, np.ndarray]:
    """SLSQP on the simplex from ``g0`` (the fallback of :func:`hull_gauge`), with the exact
    gradient -xi'W_k xi; the better of its point and ``g0``."""
    from scipy.optimize import minimize

    J = len(W)

    def f(g: np.ndarray) -> tuple[float, np.ndarray]:
        xi = np.linalg.solve(np.tensordot(g, W, 1), x)
        return float(x @ xi), -np.einsum("i,kij,j->k", xi, W, xi)

    res = minimize(
        f,
        g0,
        jac=True,
        method="SLSQP",
        bounds=[(0.0, 1.0)] * J,
        constraints=[{"type": "eq", "fun": lambda g: np.sum(g) - 1.0, "jac": lambda g: np.ones(J)}],
        options={"ftol": 1e-15, "maxiter": 500},
    )
    g = np.clip(res.x, 0.0, None)
    g = g / g.sum()
    V = f(g)[0]
    return (V, g) if V < V0 else (V0, g0)


def _quadratics(
    W: np.ndarray, G: np.ndarray, X: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(xi'W_k xi per row and piece, V = x'xi per row, xi), xi = Q(gamma)^-1 x row-wise."""
    Q = np.einsum("pk,kij->pij", G, W)
    xi = np.linalg.solve(Q, X[..., None])[..., 0]
    q = np.einsum("pi,kij,pj->pk", xi, W, xi)
    return q, np.einsum("pi,pi->p", X, xi), xi


def batch_gauge(
    W: np.ndarray,
    X: np.ndarray,
    G: np.ndarray | None,
    iterations: int = GAUGE_ITERATIONS,
    tol: float = GAUGE_TOL,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(gamma*, xi, relative gap) at every row of ``X`` (no zero row; W: J x n x n): the
    active-set Newton method of :func:`hull_gauge`, vectorized over the rows that are not
    yet optimal (relative gap above ``tol``; each row's free pieces masked into one
    (J + 1) x (J + 1) system, solved by a batched pseudo-inverse), with a batched line
    search over the step lengths 2^-m, m < BACKTRACK, and the Frank-Wolfe step where the
    Newton step does not decrease V.  ``G`` warm starts it (else each row's best piece);
    a row whose step no longer decreases V stops (the floor of rounding)."""
    J = W.shape[0]
    if G is None:
        inv = np.linalg.inv(W)
        G = np.eye(J)[np.argmin(np.einsum("pi,kij,pj->pk", X, inv, X), axis=1)]
    G = np.array(G, dtype=float)
    stuck = np.zeros(len(X), dtype=bool)  # no step decreases V (the floor of rounding)
    q, V, xi = _quadratics(W, G, X)
    for _ in range(iterations):
        idx = np.flatnonzero((q.max(axis=1) - V > tol * V) & ~stuck)
        if not len(idx):
            break
        G[idx], moved = _newton_step(W, X[idx], G[idx], q[idx], V[idx], xi[idx], tol)
        stuck[idx[~moved]] = True
        q[idx], V[idx], xi[idx] = _quadratics(W, G[idx], X[idx])
    return G, xi, np.maximum(q.max(axis=1) - V, 0.0) / V


def _newton_step(
    W: np.ndarray,
    X: np.ndarray,
    G: np.ndarray,
    q: np.ndarray,
    V: np.ndarray,
    xi: np.ndarray,
    tol: float,
) -> tuple[np.ndarray, np.ndarray]:
    """One iteration of :func:`batch_gauge` on rows that are not optimal: the new gammas
    and which rows moved."""
    P, J = G.shape
    Q = np.einsum("pk,kij->pij", G, W)
    v = np.einsum("kij,pj->pki", W, xi)  # v_k = W_k xi per row
    H = 2 * np.einsum("pki,pli->pkl", v, np.linalg.solve(Q, v.swapaxes(1, 2)).swapaxes(1, 2))
    free = (G > 0) | (q > V[:, None] * (1 + tol))
    d = np.zeros_like(G)
    for _round in range(J):
        kkt = np.zeros((P, J + 1, J + 1))
        kkt[:, :J, :J] = H * free[:, :, None] * free[:, None, :] + np.eye(J) * ~free[:, :, None]
        kkt[:, :J, J] = kkt[:, J, :J] = free
        rhs = np.concatenate([q * free, np.zeros((P, 1))], axis=1)
        d = np.einsum("pij,pj->pi", np.linalg.pinv(kkt), rhs)[:, :J] * free
        blocked = free & (G <= 0) & (d < 0)
        if not blocked.any():
            break
        free &= ~blocked
    best_G, best_V = G.copy(), V.copy()
    for D in (d, np.eye(J)[np.argmax(q, axis=1)] - G):
        neg = D < 0
        t = np.minimum(1.0, np.where(neg, -G / np.where(neg, D, -1.0), np.inf).min(axis=1))
        todo = best_V >= V
        for _m in range(BACKTRACK):
            if not todo.any():
                break
            Gn = np.clip(G + t[:, None] * D, 0.0, None)
            Gn /= Gn.sum(axis=1, keepdims=True)
            Vn = _quadratics(W, Gn, X)[1]
            ok = todo & (Vn < best_V)
            best_G[ok], best_V[ok] = Gn[ok], Vn[ok]
            todo &= ~ok
            t = t / 2
    return best_G, best_V < V


def hull_boundary_points(
    Ws: Sequence[np.ndarray], count: int, rng: np.random.Generator
) -> np.ndarray:
    """``count`` points (count x n) on the boundary V(x) = 1, spread in the pieces' own
    coordinates (issue 31): a piece k drawn uniformly, a point evenly spread on its boundary
    (x = W_k^(1/2) u, u uniform on the unit sphere, :func:`lmisafe.model.sets.boundary_points`
    of E(W_k^-1, 1)), then moved radially onto the hull's boundary, x / sqrt(V(x)) (V <= 1
    there, since each piece lies in the hull)."""
    from lmisafe.model.sets import boundary_points

    ks = rng.integers(len(Ws), size=count)
    out = []
    for k in ks:
        x = boundary_points(np.linalg.inv(Ws[k]), 1.0, 1, rng)[0]
        out.append(x / np.sqrt(hull_gauge(x, Ws)[0]))
    return np.array(out).reshape(count, Ws[0].shape[0])


def hull_critical_points(
    Ws: Sequence[np.ndarray], directions: np.ndarray, M: np.ndarray | None = None
) -> list[tuple[str, np.ndarray]]:
    """:func:`lmisafe.model.sets.critical_points` of the hull B = co{E(W_k^-1, 1)}: a
    linear function's maximum over B is its largest over the pieces (the support function of
    a hull is the largest of the pieces'), and so is a convex quadratic's (attained at an
    extreme point, which lies in a piece): each worst case is the best piece's."""
    from lmisafe.model.sets import critical_points

    best: dict[tuple[str, int], tuple[float, np.ndarray]] = {}
    for W in Ws:
        P = np.linalg.inv(W)
        for n, (label, x) in enumerate(critical_points(P, 1.0, directions, M)):
            if label == "farthest":
                assert M is not None
                value = float(x @ M @ x)
            else:
                value = abs(float(np.atleast_2d(directions)[int(label)] @ x))
            key = (label, n % 2)
            if key not in best or value > best[key][0]:
                best[key] = (value, x)
    return [(label, x) for (label, _sign), (_v, x) in sorted(best.items(), key=lambda t: t[0])]


def hull_outline_2d(Ws: Sequence[np.ndarray], num: int = 240) -> np.ndarray:
    """Points (num x 2) on the boundary of a 2-D hull, by angle (for plots)."""
    t = np.linspace(0.0, 2.0 * np.pi, num)
    pts = []
    g = None
    for ti in t:
        d = np.array([np.cos(ti), np.sin(ti)])
        v, g = hull_gauge(d, Ws, g)
        pts.append(d / np.sqrt(v))
    return np.array(pts)


def _radial_volume(
    gauge: Callable[[np.ndarray], float], n: int, samples: int, seed: int
) -> tuple[float, float]:
    """(volume, standard error) of the star-shaped set {x : gauge(x) <= 1}, gauge
    homogeneous of degree 2: vol(unit ball) * mean of gauge(d)^(-n/2) over uniform unit d."""
    rng = np.random.default_rng(seed)
    d = rng.standard_normal((samples, n))
    d /= np.linalg.norm(d, axis=1)[:, None]
    r_n = np.array([gauge(di) ** (-n / 2) for di in d])
    unit = pi ** (n / 2) / _gamma(n / 2 + 1)
    return float(unit * r_n.mean()), float(unit * r_n.std(ddof=1) / np.sqrt(samples))


def hull_volume_estimate(
    Ws: Sequence[np.ndarray], samples: int = 2000, seed: int = 0
) -> tuple[float, float]:
    """(estimated volume of B = co{E(W_k^-1, 1)}, its standard error), by sampling uniform
    directions (module docstring).  For J = 1 it estimates the ellipsoid's volume."""
    return _radial_volume(lambda d: hull_gauge(d, Ws)[0], Ws[0].shape[0], samples, seed)


def intersection_volume_estimate(
    Ps: Sequence[np.ndarray], samples: int = 2000, seed: int = 0
) -> tuple[float, float]:
    """(estimated volume of ∩_i E(P_i, 1), its standard error): the same sampling, with the
    gauge max_i x'P_i x (pd-dilated's set certified for every constant alpha)."""
    return _radial_volume(
        lambda d: max(float(d @ P @ d) for P in Ps), Ps[0].shape[0], samples, seed
    )


def hull_levels(X: np.ndarray, Ws: Sequence[np.ndarray], budget: int = 400) -> np.ndarray:
    """V at the rows of ``X`` (a trajectory), its maximum exact: every row starts at the
    upper bound min_k x'W_k^-1 x >= V(x); rows are then evaluated exactly (:func:`hull_gauge`)
    in decreasing order of that bound until the next bound is below the largest exact value
    (no later row can exceed it).  After ``budget`` exact evaluations the remaining rows
    keep their upper bounds, so the maximum is then an over-estimate, never an under-one."""
    X = np.asarray(X, dtype=float)
    inv = [np.linalg.inv(W) for W in Ws]
    ub = np.min([np.einsum("ij,jk,ik->i", X, P, X) for P in inv], axis=0)
    out = ub.copy()
    best = -np.inf
    g = None
    for count, r in enumerate(np.argsort(-ub)):
        if ub[r] <= best or count >= budget:
            break
        out[r], g = hull_gauge(X[r], Ws, g)
        best = max(best, out[r])
    return out
