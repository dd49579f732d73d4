"""How far the gain may move and stay certified: the radius r of a certificate (issue 31).

A certificate (P, G, T, ... and K) proves its method's conditions, each a symmetric matrix
M_c(K) that must be positive (semi)definite.  The *gain radius* r is a number such that the
same certificate, with K replaced by any K + dK whose entries satisfy |dK_ij| <= r, still
satisfies every condition; so a controller implemented with rounded or fixed-point gains within
r of K is covered by the same statement.  ``lmisafe verify`` checks it, in float and exactly.

Statement and proof
-------------------
Let the method's conditions be affine in K for the other numbers fixed
(:attr:`lmisafe.methods.Method.gain_affine`: K enters the conditions of Theorem 4, Corollary
5, Theorem 3, the discrete-time and the hull methods only through A_i + B_i K, (K - G)_(j),
K X or K G, all linear in K).  Then, with E_ij the matrix with a single 1 at (i, j) and
L_c,ij = M_c(K + E_ij) - M_c(K) (the condition's change under a unit change of K_ij, exact
because M_c is affine),

    M_c(K + dK) = M_c(K) + sum_ij dK_ij L_c,ij.

Let N_c = sum_ij |L_c,ij| (entrywise absolute values) and D_c = diag(N_c 1) (its row sums).
For |dK_ij| <= r the perturbation E = sum_ij dK_ij L_c,ij is symmetric with |E| <= r N_c
entrywise, so r D_c + E has diagonal entries r (N_c 1)_k + E_kk >= r sum_{l != k} N_c,kl
>= sum_{l != k} |E_kl|: it is diagonally dominant with a non-negative diagonal, hence
positive semidefinite (Gershgorin).  Therefore

    M_c(K) - r D_c  >  0   (resp. >= 0)   implies   M_c(K + dK) = (M_c(K) - r D_c) + (r D_c + E) > 0

(resp. >= 0) for every such dK.  Equally, ||E||_2 <= ||E||_F <= r ||N_c||_F, so
M_c(K) - r n_F I > 0 with n_F >= ||N_c||_F implies the same (Weyl); and both may be stated on the
equilibrated D M_c D, D diagonal > 0 (a congruence).  ``verify --exact`` checks these
*radius conditions* for every condition that depends on K, building L_c,ij from the stored
numbers in exact rationals, and accepts the condition when one of the four is proved (the
Weyl forms are the float check's own criterion, so a float ``pass`` is not contradicted by
the exact check).

Float check.  The float verifier's numbers are :class:`~lmisafe.linalg.Bounded`: a value and a
rigorous bound on the distance of the exact number to it, and every operation's bound holds
for *any* exact inputs within their bounds (|xy - ab| <= |a| |y - b| + |b| |x - a| +
|x - a| |y - b|, and so on).  Widening every K_ij's bound by r therefore gives, in one
evaluation of the conditions, an enclosure Mv +- E of M_c(K + dK) for every |dK_ij| <= r,
and the float test (smallest eigenvalue of Mv above ||E||_F plus the eigensolver's error,
Weyl's inequality) proves all of them positive definite at once: the radius condition in
float is the condition itself at the widened K (no affinity needed; ``pass`` proves the
claim, ``fail`` means M_c(K) itself is not positive, and what it leaves open is decided by the
exact radius condition above, which implies the claim as well).

Which conditions and entries depend on K at all is read off one evaluation with K = NaN in
float64: an entry whose computation never touches K is not NaN, and its L_c,ij is exactly
zero (not re-checked).  A condition stating that K is the
problem's given K (problem P1) is not part of the radius claim: the claim is about K + dK.

The radius stored is derived from the margins: for each condition that depends on K, the
largest r_c with M_c(K) - r_c D_c > 0 is 1 / lambda_max(L^-1 D_c L^-T) (M_c = L L'), and r is
slightly less than the smallest r_c, rounded down to two significant digits (then checked like
everything else; halved until the float check passes, else 0).  r is in the units of K's
entries (the problem's input over state units) and the same bound for every entry.

References
----------
Lacerda & Silva, Theorem 4 (26)-(27) (the conditions in P-coordinates); Horn & Johnson,
*Matrix Analysis*, Gershgorin's theorem and diagonally dominant matrices (Thm. 6.1.1,
Thm. 6.1.10).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from lmisafe.methods.conditions import Condition

__all__ = ["RADIUS_EQUATION", "interval_conditions", "largest_radius", "radius_conditions"]

#: ``Condition.equation`` of a radius condition.
RADIUS_EQUATION = "radius"

Conditions = Callable[[Mapping[str, Any]], list[Condition]]


def _without_given(values: Mapping[str, Any]) -> dict[str, Any]:
    return {k: x for k, x in values.items() if k != "K_given"}


def _as_float(x: Any) -> Any:
    """Bounded / Fraction numbers (arrays, lists) as float64, anything else unchanged."""
    if isinstance(x, np.ndarray):
        return np.array([_as_float(y) for y in x.ravel()], dtype=float).reshape(x.shape)
    if isinstance(x, list):
        return [_as_float(y) for y in x]
    if isinstance(x, bool | str) or x is None:
        return x
    try:
        return float(x)
    except (TypeError, ValueError):
        return x


def _dependence(conditions: Conditions, values: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """Condition name -> boolean mask of the entries that depend on K (float64, K = NaN)."""
    v = {k: _as_float(x) for k, x in _without_given(values).items()}
    K = np.asarray(v["K"], dtype=float)
    probe = {**v, "K": np.full(K.shape, np.nan)}
    with np.errstate(all="ignore"):
        conds = conditions(probe)
    out = {}
    for c in conds:
        mask = np.isnan(np.asarray(c.matrix, dtype=float))
        if mask.any():
            out[c.name] = mask
    return out


def _sensitivities(
    conditions: Conditions, values: Mapping[str, Any], names: Mapping[str, np.ndarray]
) -> tuple[dict[str, Condition], dict[str, np.ndarray]]:
    """(the conditions at K by name, N_c = sum_ij |L_c,ij|) in the values' own arithmetic,
    for the conditions in ``names`` (entries outside their mask are 0)."""
    v = _without_given(values)
    K = v["K"]
    base = {c.name: c for c in conditions(v) if c.name in names}
    sums: dict[str, Any] = {}
    nu, nx = np.shape(K)
    for i in range(nu):
        for j in range(nx):
            Kp = np.array(K, copy=True)
            Kp[i, j] = Kp[i, j] + 1
            for c in conditions({**v, "K": Kp}):
                if c.name not in base:
                    continue
                M0 = base[c.name].matrix
                if np.shape(c.matrix) != np.shape(M0):
                    raise ValueError(f"{c.name}: its size depends on K")
                mask = names[c.name]
                n = M0.shape[0]
                N = sums.get(c.name)
                if N is None:
                    N = np.full((n, n), 0 * M0[0, 0], dtype=object)
                for a in range(n):
                    for b in range(n):
                        if mask[a, b]:
                            N[a, b] = N[a, b] + abs(c.matrix[a, b] - M0[a, b])
                sums[c.name] = N
    return base, sums


def radius_conditions(conditions: Conditions, values: Mapping[str, Any], r: Any) -> list[Condition]:
    """The radius conditions M_c(K) - r D_c (module doc) for every condition that depends
    on K, named after it, in the arithmetic of ``values`` and ``r`` (Bounded or Fraction).

    Raises ValueError when the conditions cannot be probed (their size depends on K)."""
    names = _dependence(conditions, values)
    base, sums = _sensitivities(conditions, values, names)
    out = []
    for name, c in base.items():
        N = sums.get(name)
        M = np.array(c.matrix, dtype=object, copy=True)
        if N is not None:
            M = _radius_matrix(M, N, r, c.strict)
        out.append(
            replace(c, name=f"{name} for every |dK_ij| <= r", equation=RADIUS_EQUATION, matrix=M)
        )
    return out


def _radius_matrix(M: np.ndarray, N: np.ndarray, r: Any, strict: bool = True) -> np.ndarray:
    """A sufficient radius condition for M + E, |E| <= r N entrywise.  Four candidates,
    each implying the claim: M - r diag(row sums of N) (Gershgorin: the module docstring)
    and M - r n_F I with n_F >= ||N||_F (||E||_2 <= ||E||_F <= r ||N||_F, Weyl: the float
    check's own criterion), each on M itself and on the equilibrated D M D (D = diag(d),
    d_k ~ |M_kk|^-1/2: D (M + E) D > 0 iff M + E > 0, and |D E D| <= r D N D), so that a
    float ``pass`` (decided on M or on its equilibration) is proved exactly too.  They are
    ranked by their smallest eigenvalue relative to the diagonal in float64; in exact
    arithmetic, unless the best is clearly positive (CLEAR_MARGIN), the first candidate
    proved is returned, else the best (any one proved proves the claim)."""
    from fractions import Fraction

    n = M.shape[0]
    exact = any(isinstance(x, Fraction) for x in M.ravel())

    def scale(k: int) -> Any:
        try:
            m = abs(float(M[k, k]))
        except OverflowError:
            m = math.inf
        d = 1.0 / math.sqrt(m) if 0.0 < m < math.inf else 1.0
        return Fraction(d) if exact else d

    d = [scale(k) for k in range(n)]
    Ms = np.array([[d[a] * M[a, b] * d[b] for b in range(n)] for a in range(n)], dtype=object)
    Ns = np.array([[d[a] * N[a, b] * d[b] for b in range(n)] for a in range(n)], dtype=object)
    candidates = []
    for X, Y in ((M, N), (Ms, Ns)):
        gersh = np.array(X, dtype=object, copy=True)
        frob = np.array(X, dtype=object, copy=True)
        nf = _sqrt_upper(sum(Y[a, b] * Y[a, b] for a in range(n) for b in range(n)))
        for a in range(n):
            gersh[a, a] = gersh[a, a] - r * sum(Y[a, b] for b in range(n))
            frob[a, a] = frob[a, a] - r * nf
        candidates += [gersh, frob]

    def relative(X: np.ndarray) -> float:
        try:
            Xf = np.asarray(X, dtype=float)
            top = float(np.abs(np.diag(Xf)).max())
            lam = float(np.linalg.eigvalsh(Xf).min())
        except (np.linalg.LinAlgError, TypeError, ValueError, OverflowError):
            return -math.inf
        return lam / top if top > 0 and math.isfinite(lam) else -math.inf

    ranked = sorted(candidates, key=relative, reverse=True)
    if exact and relative(ranked[0]) < CLEAR_MARGIN:  # else the verifier's own exact
        # check of ranked[0] decides (proving it here too would do that work twice)
        from lmisafe.linalg import exact_pd, exact_psd

        for X in ranked:
            if (exact_pd if strict else exact_psd)(X)[0]:
                return X
    return ranked[0]


#: A radius candidate whose smallest eigenvalue is this far above zero, relative to its
#: diagonal, in float64 is returned without an exact pre-check (float rounding is ~1e-16).
CLEAR_MARGIN = 1e-6


def _sqrt_upper(x: Any) -> Any:
    """A number >= sqrt(x) in x's arithmetic: for a Fraction p/q a rational, by integer
    square roots, (isqrt(p q 4^k) + 1) / (q 2^k) with k = 64 (relative excess <= 2^-64 once
    p q >= 1); a float64 value rounded up otherwise."""
    from fractions import Fraction

    if isinstance(x, Fraction):
        if x <= 0:
            return Fraction(0)
        k = 64
        return Fraction(math.isqrt(x.numerator * x.denominator * 4**k) + 1, x.denominator * 2**k)
    return math.nextafter(math.sqrt(float(x)), math.inf) * (1 + 1e-15)


def interval_conditions(
    conditions: Conditions, values: Mapping[str, Any], r: float
) -> list[Condition]:
    """The radius conditions for the *float* check (module doc, "Float check"): every
    condition that depends on K, built once in :class:`~lmisafe.linalg.Bounded` arithmetic
    from K_ij widened by r, so that its enclosure holds M_c(K + dK) for every |dK_ij| <= r;
    named and ordered as :func:`radius_conditions` (whose exact check decides what this one
    leaves open)."""
    from lmisafe.linalg import TINY, Bounded, U

    names = _dependence(conditions, values)
    v = _without_given(values)
    K = v["K"]
    wide = np.empty(np.shape(K), dtype=object)
    for idx, x in np.ndenumerate(K):
        wide[idx] = Bounded(x.v, x.e + r * (1 + 4 * U) + TINY)
    out = []
    for c in conditions({**v, "K": wide}):
        if c.name in names:
            out.append(
                replace(c, name=f"{c.name} for every |dK_ij| <= r", equation=RADIUS_EQUATION)
            )
    return out


def _largest_rc(M: np.ndarray, d: np.ndarray) -> float:
    """The largest r with M - r diag(d) > 0 (M > 0, d >= 0): 1 / lambda_max(L^-1 D L^-T)."""
    try:
        L = np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        return 0.0
    Li = np.linalg.inv(L)
    lam = float(np.linalg.eigvalsh((Li * d) @ Li.T).max())
    return math.inf if lam <= 0 else 1.0 / lam


def largest_radius(conditions: Conditions, values: Mapping[str, Any]) -> float:
    """The radius to state (module doc): from the margins of the float conditions, 0.9 times
    the smallest r_c rounded down to two significant digits (0 when none can be stated)."""
    try:
        names = _dependence(conditions, values)
        if not names:
            return 0.0
        base, sums = _sensitivities(conditions, values, names)
    except (ValueError, ArithmeticError, TypeError, np.linalg.LinAlgError):
        return 0.0
    rs = []
    for name, c in base.items():
        M = np.asarray(c.matrix, dtype=float)
        N = sums.get(name)
        d = np.zeros(M.shape[0]) if N is None else np.asarray(N, dtype=float).sum(axis=1)
        if not np.all(np.isfinite(M)) or not np.all(np.isfinite(d)):
            return 0.0
        rs.append(_largest_rc((M + M.T) / 2, d))
    r = 0.9 * min(rs)
    if not math.isfinite(r) or r <= 0:
        return 0.0
    e = math.floor(math.log10(r)) - 1
    return float(f"{math.floor(r / 10.0**e)}e{e}")  # a short decimal, rounded down
