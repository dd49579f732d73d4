"""Ellipsoid numerics for E(M, m) = {x : x'Mx <= m} (eqs. (10)-(12) of the paper).

Containment of centred ellipsoids is a generalized eigenvalue question (the S-procedure is
lossless for two quadratic forms): E(M1, m1) is inside E(M2, m2) iff M2/m2 <= M1/m1, i.e. iff
the largest generalized eigenvalue of (M2/m2, M1/m1) is at most 1.  The slab
D_u = {x : |c x| <= mu} of (8) contains E(P, p) iff p c P^-1 c' <= mu^2.

numpy (and scipy for the generalized eigenproblem) only; no solver.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "boundary_points",
    "containment_ratio",
    "critical_points",
    "ellipse_2d",
    "farthest_point",
    "max_linear",
    "projection",
    "semi_axes",
    "support_point",
    "volume",
]


def containment_ratio(M_in: np.ndarray, m_in: float, M_out: np.ndarray, m_out: float) -> float:
    """max over E(M_in, m_in) of x'M_out x / m_out; E(M_in, m_in) is inside E(M_out, m_out)
    iff the ratio is <= 1.

    It is the largest generalized eigenvalue of (M_out/m_out, M_in/m_in).
    """
    L = np.linalg.cholesky(M_in / m_in)
    Li = np.linalg.inv(L)
    C = Li @ (M_out / m_out) @ Li.T
    return float(np.linalg.eigvalsh((C + C.T) / 2).max())


def max_linear(c: np.ndarray, P: np.ndarray, p: float) -> float:
    """max over E(P, p) of |c x| = sqrt(p c P^-1 c')."""
    c = np.atleast_2d(c)
    v = float((c @ np.linalg.solve(P, c.T)).item())
    return float(np.sqrt(max(p * v, 0.0)))


def semi_axes(P: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray]:
    """Semi-axis lengths (descending) and directions (columns) of E(P, p)."""
    lam, vec = np.linalg.eigh((P + P.T) / 2)
    order = np.argsort(lam)
    return np.sqrt(p / lam[order]), vec[:, order]


def volume(P: np.ndarray, p: float) -> float:
    """Volume (area for n = 2) of E(P, p): vol(unit ball) * p^(n/2) / sqrt(det P)."""
    from math import gamma, pi

    n = P.shape[0]
    unit = pi ** (n / 2) / gamma(n / 2 + 1)
    _sign, logdet = np.linalg.slogdet(P)
    return float(unit * p ** (n / 2) * np.exp(-0.5 * logdet))


def projection(P: np.ndarray, p: float, dims: tuple[int, int]) -> tuple[np.ndarray, float]:
    """The projection of E(P, p) onto coordinates ``dims``: E(Q, p) with Q^-1 the
    corresponding 2x2 block of P^-1."""
    Pi = np.linalg.inv(P)
    idx = np.ix_(dims, dims)
    return np.linalg.inv(Pi[idx]), p


def ellipse_2d(P: np.ndarray, p: float, num: int = 200) -> np.ndarray:
    """Points (num x 2) on the boundary of the 2-D ellipse E(P, p)."""
    t = np.linspace(0.0, 2.0 * np.pi, num)
    circle = np.vstack([np.cos(t), np.sin(t)])
    L = np.linalg.cholesky(P / p)
    return np.linalg.solve(L.T, circle).T


def boundary_points(P: np.ndarray, p: float, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` random points (count x n) on the boundary x'Px = p, evenly spread in the
    ellipsoid's own coordinates: x = sqrt(p) L^-T u with P = L L' and u uniform on the unit
    sphere (issue 31; directions uniform in the raw coordinates crowd the long axes of a thin
    ellipsoid, and miss the ends of a set written in mixed units)."""
    n = P.shape[0]
    u = rng.standard_normal((count, n))
    u /= np.linalg.norm(u, axis=1)[:, None]
    L = np.linalg.cholesky((P + P.T) / 2)
    return np.sqrt(p) * np.linalg.solve(L.T, u.T).T


def support_point(c: np.ndarray, P: np.ndarray, p: float) -> np.ndarray:
    """The maximiser of c'x over E(P, p): sqrt(p) P^-1 c / sqrt(c'P^-1 c) (on the boundary)."""
    c = np.asarray(c, dtype=float).reshape(-1)
    w = np.linalg.solve(P, c)
    q = float(c @ w)
    return np.sqrt(p / q) * w if q > 0 else np.zeros_like(c)


def farthest_point(M: np.ndarray, P: np.ndarray, p: float) -> np.ndarray:
    """A maximiser of x'Mx over E(P, p) (on its boundary): the generalized eigenvector of
    the largest eigenvalue of M v = lambda P v, scaled to v'Pv = p.  With M = S/s it is where
    E(P, p) comes closest to leaving (or touches) E(S, s)."""
    L = np.linalg.cholesky((P + P.T) / 2)
    Li = np.linalg.inv(L)
    C = Li @ M @ Li.T
    _lam, vec = np.linalg.eigh((C + C.T) / 2)
    v = Li.T @ vec[:, -1]
    return v * np.sqrt(p / float(v @ P @ v))


def critical_points(
    P: np.ndarray, p: float, directions: np.ndarray, M: np.ndarray | None = None
) -> list[tuple[str, np.ndarray]]:
    """Worst-case points of the boundary of E(P, p) (issue 31), both signs of each: the
    maximiser of |d_k x| for every row d_k of ``directions`` (labelled by its index) and,
    with ``M``, the maximiser of x'Mx (``farthest``)."""
    out = []
    for k, d in enumerate(np.atleast_2d(directions)):
        if np.any(d):
            x = support_point(d, P, p)
            out += [(str(k), x), (str(k), -x)]
    if M is not None:
        x = farthest_point(M, P, p)
        out += [("farthest", x), ("farthest", -x)]
    return out
