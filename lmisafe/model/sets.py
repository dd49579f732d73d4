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
    "ellipse_2d",
    "max_linear",
    "projection",
    "semi_axes",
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
    """``count`` random points (count x n) on the boundary x'Px = p, uniform directions."""
    n = P.shape[0]
    d = rng.standard_normal((count, n))
    q = np.einsum("ij,jk,ik->i", d, P, d)
    return d * np.sqrt(p / q)[:, None]
