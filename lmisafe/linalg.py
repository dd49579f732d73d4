"""Definiteness tests shared by the float and the exact verifier.

The condition matrices are built once (``methods/*`` with the builders of ``conditions.py``)
from object arrays whose entries are either :class:`Bounded` floats (the float check) or
:class:`fractions.Fraction` (the exact check); this module decides their sign.

* Float: every number of the certificate enters as a :class:`Bounded` float, a float64 value
  together with a rigorous bound on its distance to the *exact* rational that the exact check
  uses (the number's shortest decimal representation).  Each arithmetic operation is done in
  float64 and widens the bound by the operation's own rounding (running error analysis,
  Higham, ch. 3), so the condition matrix ``M`` comes out as a float matrix ``Mv`` and an
  entrywise bound ``E`` with ``|M_exact - Mv| <= E``.  By Weyl's inequality the smallest
  eigenvalue of ``M_exact`` lies within ``||E||_F + err_eig`` of the smallest eigenvalue that
  ``numpy.linalg.eigvalsh`` computes for ``Mv``, where ``err_eig = 64 n eps ||Mv||_F`` covers
  the backward error of the symmetric eigensolver (LAPACK guarantees p(n) eps ||Mv||_2 with
  p(n) "a modestly growing function of n"; taking p(n) = 64 n is the one assumption, and a
  generous one for the sizes here; a 1x1 matrix needs none).  A condition therefore *passes*
  only when the computed eigenvalue is above that bound, *fails* only when it is below minus
  the bound, and is *inconclusive* in between (then only the exact check decides).  So the
  float check never contradicts the exact one: pass implies proved, fail implies violated.
* Exact: symmetric Gaussian elimination (LDL^T) in rational arithmetic.  A symmetric matrix is
  positive definite iff every pivot of the elimination without pivoting is > 0 (Sylvester's
  criterion in another form); it is positive semidefinite iff elimination with the largest
  remaining diagonal entry as pivot never meets a negative pivot, and stops at a zero pivot
  only when the remaining block is zero.  Both are proofs, free of rounding.

References
----------
N. J. Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., SIAM 2002: the
model fl(a op b) = (a op b)(1 + d), |d| <= u (ch. 2) and running error bounds (sec. 3.3);
Weyl's inequality for symmetric perturbations; LDL^T and Sylvester's criterion (ch. 10).
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

import numpy as np

__all__ = [
    "Bounded",
    "U",
    "enclosure",
    "exact_pd",
    "exact_psd",
    "float_min_eig",
    "matmul",
    "to_bounded",
    "to_fractions",
]

#: Unit roundoff of float64 (half the machine epsilon).
U = 2.0**-53
EPS = 2.0 * U
#: Smallest positive subnormal: bounds the absolute error of an underflowing product/quotient.
TINY = 2.0**-1074
#: Backward-error factor of the symmetric eigensolver, ``err_eig = EIG_FACTOR n eps ||M||_F``.
EIG_FACTOR = 64.0
_INF = math.inf


def _const(x: Any) -> tuple[float, float]:
    """(value, error bound) of an exact constant (int or Fraction) appearing in a builder."""
    if isinstance(x, Bounded):
        return x.v, x.e
    if isinstance(x, int):
        v = float(x)
        return v, (0.0 if abs(x) <= 2**53 else U * abs(v))
    if isinstance(x, Fraction):
        v = float(x)
        return v, (0.0 if Fraction(v) == x else U * abs(v) + TINY)
    raise TypeError(
        f"a condition builder mixed a {type(x).__name__} into bounded arithmetic; use "
        "exact constants (int, Fraction) so the float and the exact checks build the same matrix"
    )


class Bounded:
    """A float64 value ``v`` with a rigorous bound ``e`` on its distance to an exact rational.

    Arithmetic with other :class:`Bounded` values, ints and Fractions is done in float64 and
    the bound grows by the propagated input errors plus the operation's rounding error
    ``u |result|`` (and ``2^-1074`` for a product or quotient that may underflow).  A
    non-finite value or bound means "unknown" and makes the condition inconclusive.
    """

    __slots__ = ("e", "v")

    def __init__(self, v: float, e: float = 0.0) -> None:
        self.v = v
        self.e = e

    @classmethod
    def of(cls, x: float) -> Bounded:
        """A stored number: exact rational = shortest decimal repr of the float ``x``.

        That decimal rounds to ``x``, so it lies within half an ulp of ``x``: at most
        ``u |x|`` (normal ``x``) or ``2^-1075`` (subnormal).  Integers are exact.
        """
        v = float(x)
        if v.is_integer() and abs(v) <= 2.0**53:
            return cls(v, 0.0)
        return cls(v, U * abs(v) + TINY)

    def __repr__(self) -> str:
        return f"Bounded({self.v!r}, {self.e!r})"

    def __float__(self) -> float:
        return self.v

    def __bool__(self) -> bool:
        return self.v != 0.0

    def __neg__(self) -> Bounded:
        return Bounded(-self.v, self.e)

    def __pos__(self) -> Bounded:
        return self

    def __abs__(self) -> Bounded:
        return Bounded(abs(self.v), self.e)

    def __add__(self, other: Any) -> Bounded:
        if isinstance(other, np.ndarray):
            return NotImplemented
        ov, oe = _const(other)
        s = self.v + ov
        return Bounded(s, self.e + oe + U * abs(s))

    __radd__ = __add__

    def __sub__(self, other: Any) -> Bounded:
        if isinstance(other, np.ndarray):
            return NotImplemented
        ov, oe = _const(other)
        s = self.v - ov
        return Bounded(s, self.e + oe + U * abs(s))

    def __rsub__(self, other: Any) -> Bounded:
        if isinstance(other, np.ndarray):
            return NotImplemented
        ov, oe = _const(other)
        s = ov - self.v
        return Bounded(s, self.e + oe + U * abs(s))

    def __mul__(self, other: Any) -> Bounded:
        if isinstance(other, np.ndarray):
            return NotImplemented
        ov, oe = _const(other)
        s = self.v * ov
        return Bounded(s, abs(self.v) * oe + abs(ov) * self.e + self.e * oe + U * abs(s) + TINY)

    __rmul__ = __mul__

    def __truediv__(self, other: Any) -> Bounded:
        if isinstance(other, np.ndarray):
            return NotImplemented
        ov, oe = _const(other)
        return _div(self.v, self.e, ov, oe)

    def __rtruediv__(self, other: Any) -> Bounded:
        if isinstance(other, np.ndarray):
            return NotImplemented
        ov, oe = _const(other)
        return _div(ov, oe, self.v, self.e)

    # Comparisons on the float value (used e.g. by max() in a builder; the bound travels on).
    def __lt__(self, other: Any) -> bool:
        return self.v < _const(other)[0]

    def __le__(self, other: Any) -> bool:
        return self.v <= _const(other)[0]

    def __gt__(self, other: Any) -> bool:
        return self.v > _const(other)[0]

    def __ge__(self, other: Any) -> bool:
        return self.v >= _const(other)[0]


def _div(av: float, ae: float, bv: float, be: float) -> Bounded:
    """a / b: |x_a/x_b - a/b| <= (|a| e_b + |b| e_a) / (|b| (|b| - e_b)) when e_b < |b|."""
    b = abs(bv)
    if not be < b:
        return Bounded(av / bv if bv else _INF, _INF)
    s = av / bv
    return Bounded(s, (abs(av) * be + b * ae) / (b * (b - be)) + U * abs(s) + TINY)


def _convert(x: Any, one: Any) -> Any:
    if isinstance(x, np.ndarray):
        out = np.empty(x.shape, dtype=object)
        for idx, v in np.ndenumerate(x):
            out[idx] = one(v)
        return out
    if isinstance(x, list | tuple):
        return type(x)(_convert(v, one) for v in x)
    if isinstance(x, float | int | np.floating | np.integer) and not isinstance(x, bool):
        return one(x)
    return x


def to_fractions(x: Any) -> Any:
    """Float (array, list) -> Fraction (object array, list) of each number's shortest decimal.

    ``repr`` of a float64 is the shortest decimal string that reads back to the same float,
    which is also what a JSON file written by Python (or by hand, with up to 15 significant
    digits) holds; the rational is exactly that decimal.
    """
    return _convert(x, lambda v: Fraction(repr(float(v))))


def to_bounded(x: Any) -> Any:
    """Float (array, list) -> :class:`Bounded` (object array, list), see :meth:`Bounded.of`."""
    return _convert(x, Bounded.of)


def enclosure(M: Any) -> tuple[np.ndarray, np.ndarray]:
    """(values, entrywise error bounds) of a matrix of Bounded / exact entries.

    A plain float matrix has no known error and is refused: the float check is only
    rigorous when every entry was computed in :class:`Bounded` arithmetic.
    """
    M = np.asarray(M)
    if M.dtype != object:
        raise TypeError("enclosure needs an object matrix of Bounded entries, not float64")
    vals = np.empty(M.shape, dtype=float)
    errs = np.empty(M.shape, dtype=float)
    for idx, x in np.ndenumerate(M):
        vals[idx], errs[idx] = _const(x)
    return vals, errs


#: :func:`matmul` of fewer scalar multiplications than this uses the scalar arithmetic.
SCALAR_BELOW = 100


def _has_bounded(X: Any) -> bool:
    return (
        isinstance(X, np.ndarray)
        and X.dtype == object
        and any(isinstance(x, Bounded) for x in X.flat)
    )


def _flint() -> Any:
    """python-flint (exact rational matrices in C), or None when it is absent or disabled
    (``LMISAFE_EXACT_BACKEND=fraction``): the exact mode then uses ``fractions.Fraction``."""
    import os

    if os.environ.get("LMISAFE_EXACT_BACKEND", "") == "fraction":
        return None
    try:
        import flint
    except ImportError:  # pragma: no cover - python-flint is a dependency
        return None
    return flint


def _is_rational_matrix(X: Any) -> bool:
    return (
        isinstance(X, np.ndarray)
        and X.dtype == object
        and X.ndim == 2
        and X.size > 0
        and all(isinstance(x, Fraction | int) and not isinstance(x, bool) for x in X.flat)
    )


def _fmpq_mat(flint: Any, X: np.ndarray) -> Any:
    q = flint.fmpq
    return flint.fmpq_mat(X.shape[0], X.shape[1], [q(x.numerator, x.denominator) for x in X.flat])


def _coprime_fraction() -> Any:
    """``(p, q) -> Fraction`` for p/q already in lowest terms (q > 0), without the gcd that
    ``Fraction(p, q)`` computes again (flint's fmpq are canonical)."""
    make = getattr(Fraction, "_from_coprime_ints", None)  # Python >= 3.12
    if make is not None:
        return make
    return lambda p, q: Fraction(p, q, _normalize=False)  # type: ignore[call-overload]  # 3.11


_FROM_COPRIME = _coprime_fraction()


def _from_fmpq_mat(M: Any) -> np.ndarray:
    rows, cols = M.nrows(), M.ncols()
    make = _FROM_COPRIME
    out = np.empty((rows, cols), dtype=object)
    for k, e in enumerate(M.entries()):
        out.flat[k] = make(int(e.p), int(e.q))
    return out


def matmul(X: Any, Y: Any) -> Any:
    """``X @ Y``; for arrays of :class:`Bounded` numbers one float64 product with a rigorous
    bound, instead of n^3 scalar operations in Python.  An enclosure as the scalar running
    error bound is, a priori rather than running, so 2-15x wider than it at n = 8..64 (still
    ~1e-13 relative, far inside the 1e-6 margins).  Assumes gradual underflow (as the scalar
    arithmetic does): no flush-to-zero mode.

    With X = Xv + dX, |dX| <= Xe (likewise Y), the exact product differs from Xv Yv by at most
    Xe |Yv| + |Xv| Ye + Xe Ye, and the float64 product fl(Xv Yv) from Xv Yv by at most
    gamma_k |Xv| |Yv| + k 2^-1074 (k the inner dimension, gamma_k = k u / (1 - k u); Higham,
    Thm 3.5, for any order of summation; the second term covers underflow).  That bound is a
    sum of nonnegative products, so its own float64 evaluation is at most gamma_(k+3) below
    the true value: it is widened by (1 + 4 (k + 4) u).  Arrays of Fractions (the exact
    check) and plain floats use ``@`` itself.
    """
    if not (_has_bounded(X) or _has_bounded(Y)):
        flint = _flint()
        if (
            flint is not None
            and _is_rational_matrix(X)
            and _is_rational_matrix(Y)
            and X.shape[0] * X.shape[1] * Y.shape[1] >= SCALAR_BELOW
        ):  # exact rationals: one product in C instead of n^3 Fraction operations
            return _from_fmpq_mat(_fmpq_mat(flint, X) * _fmpq_mat(flint, Y))
        return X @ Y
    rows = X.shape[0] if X.ndim > 1 else 1
    cols = Y.shape[-1] if Y.ndim > 1 else 1
    if rows * X.shape[-1] * cols < SCALAR_BELOW:
        return X @ Y  # tiny: the scalar Bounded arithmetic is faster than the conversions
    Xv, Xe = enclosure(X)
    Yv, Ye = enclosure(Y)
    k = Xv.shape[-1]
    aX, aY = np.abs(Xv), np.abs(Yv)
    gamma = k * U / (1.0 - k * U)
    with np.errstate(over="ignore", invalid="ignore"):
        C = Xv @ Yv
        E = aX @ Ye + Xe @ (aY + Ye) + gamma * (aX @ aY)
        E = E * (1.0 + 4.0 * (k + 4) * U) + 2.0 * k * TINY
    E = np.where(np.isfinite(E) & np.isfinite(C), E, _INF)
    if C.ndim == 0:  # 1-D @ 1-D: a number, as with ``@``
        return Bounded(float(C), float(E))
    out = np.empty(C.shape, dtype=object)
    for idx, v in np.ndenumerate(C):
        out[idx] = Bounded(float(v), float(E[idx]))
    return out


def float_min_eig(M: Any) -> tuple[float, float]:
    """(smallest eigenvalue, rigorous bound) for a symmetric matrix of :class:`Bounded` entries.

    The smallest eigenvalue of the exact matrix lies within ``bound`` of the returned value
    (``bound = inf`` when overflow made anything non-finite).
    """
    vals, errs = enclosure(M)
    if not (np.all(np.isfinite(vals)) and np.all(np.isfinite(errs))):
        return math.nan, _INF
    n = vals.shape[0]
    lam = float(np.linalg.eigvalsh(vals).min())
    data = float(np.linalg.norm(errs))
    # A 1x1 "eigenvalue" is the entry itself; otherwise the solver's backward error.
    eig = 0.0 if n == 1 else EIG_FACTOR * n * EPS * float(np.linalg.norm(vals))
    # The bound itself is computed in float: widen it by far more than its own rounding.
    return lam, (data + eig) * (1.0 + 2.0**-40) + TINY


def float_min_eig_equilibrated(M: Any) -> tuple[float, float]:
    """:func:`float_min_eig` of E M E, E = diag(2^-k_i) with 2^k_i the power of two nearest
    sqrt(|M_ii|) (1 for a zero diagonal entry).

    A congruence keeps the signs of the eigenvalues (Sylvester), so E M E is positive
    definite exactly when M is; the scaling by powers of two is exact in float64 (values and
    error bounds alike, barring underflow, which the bound's ``TINY`` covers).  For a matrix
    whose rows live on very different scales (a plant written in mixed units) the a priori
    bound of the unscaled matrix is dominated by its largest entries and cannot decide; the
    equilibrated one usually can.  The returned eigenvalue is E M E's, not M's.
    """
    vals, errs = enclosure(M)
    if not (np.all(np.isfinite(vals)) and np.all(np.isfinite(errs))):
        return math.nan, _INF
    d = np.abs(np.diag(vals))
    k = np.where(d > 0, np.round(np.log2(np.where(d > 0, d, 1.0)) / 2), 0.0)
    e = np.ldexp(1.0, (-k).astype(int))
    scaled = np.empty(vals.shape, dtype=object)
    for (i, j), v in np.ndenumerate(vals):
        f = float(e[i] * e[j])
        scaled[i, j] = Bounded(float(v) * f, float(errs[i, j]) * f + TINY)
    return float_min_eig(scaled)


def _rows(M: Any) -> list[list[Fraction]]:
    rows = np.asarray(M, dtype=object).tolist()
    for row in rows:
        for v in row:
            if not isinstance(v, Fraction | int) or isinstance(v, bool):
                raise TypeError(
                    f"exact test given a {type(v).__name__} entry: a condition builder left "
                    "rational arithmetic"
                )
    return [[Fraction(v) for v in row] for row in rows]


def _check_symmetric(a: list[list[Fraction]], what: str) -> None:
    n = len(a)
    for i in range(n):
        for j in range(i):
            if a[i][j] != a[j][i]:
                raise ValueError(f"{what} needs a symmetric matrix")


#: Working precision (bits) of the ball-arithmetic LDL^T that proves most matrices positive
#: definite before the exact fraction-free LU is needed (:func:`_ball_ldl_pd`).
BALL_PREC = 128


def _ball_ldl_pd(flint: Any, Mq: Any) -> Fraction | None:
    """A proof that the rational matrix ``Mq`` (fmpq_mat) is positive definite by LDL^T
    without pivoting in arb ball arithmetic (python-flint): every entry is a ball that
    contains the exact value, every operation's result a ball containing the exact result,
    so if each pivot ball lies strictly above 0 the exact pivots are positive, and M is
    positive definite.  Returns the smallest pivot's midpoint (for display), or None when a
    ball does not decide (then the exact LU does).  7-15x faster than the fraction-free LU on
    the verifier's 65 x 65 matrices, whose integers grow to thousands of bits."""
    n = Mq.nrows()
    old = flint.ctx.prec
    flint.ctx.prec = BALL_PREC
    try:
        A = flint.arb_mat(Mq)
        a = [[A[i, j] for j in range(i + 1)] for i in range(n)]  # the lower triangle
        smallest = None
        for k in range(n):
            piv = a[k][k]
            if not piv > 0:  # a ball touching or below 0: undecided here
                return None
            smallest = piv if smallest is None or piv.mid() < smallest.mid() else smallest
            inv = 1 / piv
            for i in range(k + 1, n):
                ri, f = a[i], a[i][k] * inv
                for j in range(k + 1, i + 1):
                    ri[j] -= f * a[j][k]
        assert smallest is not None
        mid = smallest.mid().man_exp()
        return Fraction(int(mid[0])) * Fraction(2) ** int(mid[1])
    finally:
        flint.ctx.prec = old


def exact_pd(M: Any) -> tuple[bool, Fraction]:
    """Exact test that the symmetric rational matrix M is positive definite.

    Returns
    -------
    (is_pd, pivot) : the verdict and the smallest pivot met (the first non-positive one when
    the verdict is False).  With python-flint a definite matrix is usually proved by ball
    arithmetic (:func:`_ball_ldl_pd`; the verdict is rigorous, the pivot then the midpoint of
    its ball, within 2^-100 relative of the exact one), otherwise by an exact LU.
    """
    a = _rows(M)
    _check_symmetric(a, "exact_pd")
    n = len(a)
    flint = _flint()
    if flint is not None and n > 1:
        # the LDL^T pivots without pivoting are ratios of leading principal minors,
        # d_k = det(M_k) / det(M_(k-1)) (Sylvester): the same verdict and pivots, in C
        Mq = _fmpq_mat(flint, np.array(a, dtype=object))
        proved = _ball_ldl_pd(flint, Mq)
        if proved is not None:
            return True, proved
        # one fraction-free LU (Bareiss) of the integer matrix den * M: without a row
        # exchange, U's diagonal holds its leading principal minors, and M's pivots are
        # the ratios divided by den; a row exchange means a zero minor (fall through)
        num, den_f = Mq.numer_denom()
        Pm, _L, _D, U = num.fflu()
        if Pm == flint.fmpz_mat(n, n, [int(i == j) for i in range(n) for j in range(n)]):
            den = Fraction(int(den_f))
            prev_minor = Fraction(1)
            smallest_f: Fraction | None = None
            for k in range(n):
                minor = Fraction(int(U[k, k]))
                piv = minor / prev_minor / den
                if piv <= 0:
                    return False, piv
                smallest_f = piv if smallest_f is None else min(smallest_f, piv)
                prev_minor = minor
            return True, smallest_f if smallest_f is not None else Fraction(0)
        prev = Fraction(1)
        smallest_q: Fraction | None = None
        for k in range(1, n + 1):
            sub = flint.fmpq_mat(k, k, [Mq[i, j] for i in range(k) for j in range(k)])
            d = sub.det()
            det = Fraction(int(d.p), int(d.q))
            piv = det / prev
            if piv <= 0:
                return False, piv
            smallest_q = piv if smallest_q is None else min(smallest_q, piv)
            prev = det
        return True, smallest_q if smallest_q is not None else Fraction(0)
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

    Positive definite matrices are decided (and their pivots reported) by :func:`exact_pd`;
    otherwise elimination with the largest remaining diagonal entry as pivot; returns the
    verdict and the smallest pivot used (0 when the remaining block vanished, negative when
    violated; a zero diagonal with a nonzero off-diagonal entry in its row is a violation,
    reported as pivot -1).
    """
    a = _rows(M)
    _check_symmetric(a, "exact_psd")
    n = len(a)
    # positive definite (exact_pd: one fraction-free LU in C with python-flint, the same
    # natural-order pivots in Fractions without) implies semidefinite; only a matrix that is
    # not definite (singular at the boundary, or violated) needs the pivoted elimination
    definite, pivot = exact_pd(a)
    if definite:
        return True, pivot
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


def exact_charpoly(M: Any) -> list[Fraction]:
    """Coefficients [1, c_1, ..., c_n] of det(lambda I - M) for a square matrix of Fractions
    (Faddeev-LeVerrier, exact: n matrix products of rationals)."""
    a = _rows(M)
    n = len(a)
    coeffs = [Fraction(1)]
    Mk = [[Fraction(0)] * n for _ in range(n)]  # M_0 = 0
    for k in range(1, n + 1):
        # M_k = A M_(k-1) + c_(k-1) I;  c_k = -tr(A M_k) / k
        prev = Mk
        Mk = [
            [sum((a[i][m] * prev[m][j] for m in range(n)), Fraction(0)) for j in range(n)]
            for i in range(n)
        ]
        for i in range(n):
            Mk[i][i] += coeffs[-1]
        tr = sum(
            (sum((a[i][m] * Mk[m][i] for m in range(n)), Fraction(0)) for i in range(n)),
            Fraction(0),
        )
        coeffs.append(-tr / k)
    return coeffs


def schur_stable(coeffs: list[Fraction]) -> bool:
    """Whether every root of sum_k coeffs[k] z^(n-k) lies in the open unit disc, exactly:
    the bilinear map z = (1 + s)/(1 - s) takes the open unit disc onto the open left
    half-plane, so the roots are inside iff those of
    q(s) = sum_k coeffs[k] (1 + s)^(n-k) (1 - s)^k have negative real parts
    (:func:`routh_hurwitz`).  deg q < n means z = -1 is a root (on the circle): not inside."""
    n = len(coeffs) - 1

    def mul(a: list[Fraction], b: list[Fraction]) -> list[Fraction]:
        out = [Fraction(0)] * (len(a) + len(b) - 1)
        for i, x in enumerate(a):
            for j, y in enumerate(b):
                out[i + j] += x * y
        return out

    q = [Fraction(0)] * (n + 1)  # ascending powers of s
    for k, c in enumerate(coeffs):
        term = [Fraction(c)]
        for _ in range(n - k):
            term = mul(term, [Fraction(1), Fraction(1)])
        for _ in range(k):
            term = mul(term, [Fraction(1), Fraction(-1)])
        for i, t in enumerate(term):
            q[i] += t
    lead = q[n]
    if lead == 0:
        return False
    return routh_hurwitz([x / lead for x in reversed(q)])


def routh_hurwitz(coeffs: list[Fraction]) -> bool:
    """Whether every root of the polynomial sum_k coeffs[k] s^(n-k) (leading coefficient
    > 0) has a negative real part: every entry of the first column of the Routh array is
    positive (Routh 1877, Hurwitz 1895); a zero or a sign change there means a root with
    real part >= 0.  Exact for rational coefficients."""
    if not coeffs or coeffs[0] <= 0:
        raise ValueError("the leading coefficient must be positive")
    n = len(coeffs) - 1
    if n == 0:
        return True
    rows = [list(coeffs[0::2]), list(coeffs[1::2])]
    width = len(rows[0])
    rows[1] += [Fraction(0)] * (width - len(rows[1]))
    for _ in range(n - 1):
        r1, r2 = rows[-2], rows[-1]
        if r2[0] <= 0:
            return False
        nxt = [(r2[0] * r1[j + 1] - r1[0] * r2[j + 1]) / r2[0] for j in range(width - 1)]
        rows.append([*nxt, Fraction(0)])
    return all(r[0] > 0 for r in rows[: n + 1])
