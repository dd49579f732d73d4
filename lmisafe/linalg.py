"""Definiteness tests shared by the float and the exact verifier.

The same condition matrices are built once (``methods/*``) from either float64 arrays or
object arrays of :class:`fractions.Fraction`; this module decides their sign.

* Float: the smallest eigenvalue (``numpy.linalg.eigvalsh``) against a rounding bound, so a
  value within rounding of zero is reported as *inconclusive*, never as a pass.
* Exact: symmetric Gaussian elimination (LDL^T) in rational arithmetic.  A symmetric matrix is
  positive definite iff every pivot of the elimination without pivoting is > 0 (Sylvester's
  criterion in another form); it is positive semidefinite iff elimination with the largest
  remaining diagonal as pivot never meets a negative pivot, and stops at a zero pivot only
  when the remaining block is zero.  Both are proofs, free of rounding.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np

__all__ = ["exact_pd", "exact_psd", "float_min_eig", "rounding_bound", "to_fractions"]

EPS = float(np.finfo(float).eps)


def to_fractions(x: Any) -> Any:
    """Float (array) -> Fraction (object array) of each number's shortest decimal repr.

    ``repr`` of a float64 is the shortest decimal string that reads back to the same float,
    which is also what a JSON file written by Python holds; the rational is exactly that
    decimal.
    """
    if isinstance(x, np.ndarray):
        out = np.empty(x.shape, dtype=object)
        for idx, v in np.ndenumerate(x):
            out[idx] = Fraction(repr(float(v)))
        return out
    if isinstance(x, list | tuple):
        return type(x)(to_fractions(v) for v in x)
    if isinstance(x, float | int | np.floating | np.integer):
        return Fraction(repr(float(x)))
    return x


def rounding_bound(M: np.ndarray, lam: np.ndarray) -> float:
    """A bound below which the sign of an eigenvalue computed in float64 is not trusted.

    Symmetric eigensolvers are backward stable (error ~ n eps ||M||); the matrix itself was
    formed from products of the certificate's matrices, so the entries' magnitude enters too.
    """
    n = M.shape[0]
    scale = max(float(np.max(np.abs(lam))), float(np.max(np.abs(M))), 1e-300)
    return 64.0 * n * EPS * scale


def float_min_eig(M: np.ndarray) -> tuple[float, float]:
    """(smallest eigenvalue, rounding bound) of the symmetric part of a float matrix."""
    M = np.asarray(M, dtype=float)
    Ms = (M + M.T) / 2.0
    lam = np.linalg.eigvalsh(Ms)
    return float(lam.min()), rounding_bound(Ms, lam)


def _rows(M: Any) -> list[list[Fraction]]:
    return [[Fraction(v) for v in row] for row in np.asarray(M, dtype=object).tolist()]


def exact_pd(M: Any) -> tuple[bool, Fraction]:
    """Exact test that the symmetric rational matrix M is positive definite.

    Returns
    -------
    (is_pd, pivot) : the verdict and the smallest pivot met (the first non-positive one when
    the verdict is False).
    """
    a = _rows(M)
    n = len(a)
    for i in range(n):
        for j in range(i):
            if a[i][j] != a[j][i]:
                raise ValueError("exact_pd needs a symmetric matrix")
    smallest: Fraction | None = None
    for k in range(n):
        piv = a[k][k]
        if piv <= 0:
            return False, piv
        smallest = piv if smallest is None else min(smallest, piv)
        row_k = a[k]
        for i in range(k + 1, n):
            f = a[i][k] / piv
            if f:
                row_i = a[i]
                for j in range(k + 1, n):
                    if row_k[j]:
                        row_i[j] -= f * row_k[j]
    return True, smallest if smallest is not None else Fraction(0)


def exact_psd(M: Any) -> tuple[bool, Fraction]:
    """Exact test that the symmetric rational matrix M is positive semidefinite.

    Elimination with the largest remaining diagonal entry as pivot; returns the verdict and
    the smallest pivot used (0 when the remaining block vanished, negative when violated).
    """
    a = _rows(M)
    n = len(a)
    for i in range(n):
        for j in range(i):
            if a[i][j] != a[j][i]:
                raise ValueError("exact_psd needs a symmetric matrix")
    active = list(range(n))
    smallest: Fraction | None = None
    while active:
        k = max(active, key=lambda i: a[i][i])
        piv = a[k][k]
        if piv < 0:
            return False, piv
        if piv == 0:
            ok = all(a[i][j] == 0 for i in active for j in active)
            return ok, Fraction(0) if ok else Fraction(-1)
        smallest = piv if smallest is None else min(smallest, piv)
        active.remove(k)
        for i in active:
            f = a[i][k] / piv
            if f:
                for j in active:
                    a[i][j] -= f * a[k][j]
    return True, smallest if smallest is not None else Fraction(0)
