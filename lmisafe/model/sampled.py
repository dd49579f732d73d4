"""The sampled-data plant under a held input: a rigorous polytopic cover of its transitions.

A continuous plant x' = A(alpha) x + B(alpha) u, alpha in the unit simplex (constant), with
u(t) = u_k held over [kT, (k+1)T) (``time: {kind: sampled, step: T}``).  With

    M(alpha) = [[A(alpha), B(alpha)], [0, 0]] = sum_i alpha_i M_i,
    exp(M(alpha) tau) = [[Phi(tau, alpha), Gamma(tau, alpha)], [0, I]],

the state between samples is x(kT + tau) = X(tau, alpha) [x_k; u_k] with X = [Phi, Gamma],
the top n_x rows of the exponential.  X(T, alpha) is the sampled plant; it is *not* in the
hull of the vertices' X(T, e_i) (``lmisafe discretize`` measures the gap).  This module gives,
for each tau_j = j T / G of a grid (j = 0..G), finitely many matrices C_beta(tau_j) and radii
such that, for every alpha in the simplex,

    X(T, alpha) ∈ conv{C_beta(T)} + {E : ||E||_2 <= r_T}, and for tau in [0, T]
    X(tau, alpha) ∈ conv{C_beta(tau_j) : j next to tau} + {E : ||E||_2 <= r_j}.

The cover
---------
*Taylor, homogenized, in Bernstein form.*  The Taylor polynomial of degree p,
F_p(alpha) = sum_(k<=p) (tau M(alpha))^k / k!, is a polynomial of degree p in alpha; on the
simplex (sum alpha_i = 1) each term is homogenized to degree p by (sum alpha_i)^(p-k), and in
the Bernstein basis b_beta(alpha) = p!/beta! alpha^beta (|beta| = p, b_beta >= 0, sum = 1),
F_p(alpha) = sum_beta b_beta(alpha) C_beta: the truncated series lies in conv{C_beta}.  The
C_beta come from the Horner form P_p = I, P_(k-1) = I + (tau/k) M P_k (P_0 = F_p), each step
in Bernstein coefficients of rising degree d = p - k + 1: the constant I has every
coefficient I, and alpha_i b^(d-1)_gamma = (gamma_i + 1)/d b^d_(gamma + e_i) gives

    [M(alpha) Q]_beta = sum_(i: beta_i > 0) (beta_i / d) M_i Q_(beta - e_i).

Only the top rows are carried (the bottom rows of every P_k are [0, I]): M_i P = [A_i x +
[0, B_i]] for P = [[x], [0, I]].  At a vertex alpha = e_i the Bernstein form interpolates:
C_(p e_i) is the Taylor polynomial of exp(M_i tau) itself.

*The remainder.*  ||M(alpha)||_2 <= sum_i alpha_i ||M_i||_2 <= mu := max_i ||M_i||_F (the
norm is convex), so ||exp(tau M) - F_p||_2 <= sum_(k>p) (mu tau)^k / k!
<= (mu tau)^(p+1) / (p+1)! * (p+2) / (p+2 - mu tau) (a geometric tail, mu tau < p + 2), and
the top rows are a submatrix: ||X(tau, alpha) - F_p^top(alpha)||_2 <= eps_R(tau).

*Many vertices.*  The count C(p + N - 1, N - 1) explodes with N and p (560 at N = 4,
p = 13).  Where it exceeds :data:`MAX_FULL`, the cover keeps only the N vertex matrices
C_(p e_i) (the Taylor polynomials of the vertices) and adds to the radius
rho = max_beta ||C_beta - sum_i (beta_i / p) C_(p e_i)||_F, a rigorous bound of the
nonlinearity of the sampled plant in alpha (the degree-p Bernstein coefficients of the
affine interpolant are sum_i (beta_i / p) C_(p e_i)): the LMIs stay N per grid point, at
the price of that margin (small when ||A_i - A_j|| T is; 2e-3 on a 4-state chain at T = 0.3,
5.5e-2 on the oscillator at T = 0.8, which keeps its 29 matrices).

*Units of the input.*  The input column is scaled by a power of two c <= 1 (||B c|| <= ||A||,
:func:`input_scale`) before any bound is taken: exp([[A, B c], [0, 0]] tau) has top rows
[Phi, Gamma c], the cover is the same one mapped back exactly, and the radii bound
perturbations E_c of [Phi, Gamma c] (a perturbation of [Phi, Gamma] is E_c diag(I, 1/c)),
so an input in other units (B 1000 times larger) does not inflate mu.  (The design's
balanced coordinates, x = T x~, u = D u~ with D = diag(u_max), are such a case.)

*Between grid points.*  On [tau_g, tau_(g+1)] (h = T/G) X(tau) is within the chord
(1 - lam) X(tau_g) + lam X(tau_(g+1)) by at most (h^2/8) sup ||X''||, and
X'' = X(tau) M(alpha)^2 (X(tau) is the top rows of exp(M tau)), with
||X(tau)|| <= ||X(tau_g)|| ||exp(M s)|| <= (max_beta ||C_beta(tau_g)||_F + eps_R(tau_g)) e^(mu h).
So X(tau, alpha) lies in conv{C_beta(tau_g)} ∪ {C_beta(tau_(g+1))} plus a ball of radius
max(eps_R(tau_g), eps_R(tau_(g+1))) + chord_g.  The radius ``between_radius[j]`` of grid point
j is the larger one of its (one or two) adjacent intervals: conditions at every C_beta(tau_j),
j = 0..G, with that radius cover every tau in [0, T].

Every number here is computed in the arithmetic of the inputs: float64 (the design, untrusted),
:class:`~lmisafe.linalg.Bounded` (verify's float check, with rigorous error bounds) or
:class:`fractions.Fraction` (verify's exact check): the C_beta and the radii are then what
verify itself computes from the embedded problem, never numbers read from a certificate.  The
degrees and the grid (which cover, not whether it is one) are chosen in float64 from the
plain data (:func:`default_rule`, :func:`point_degrees`), the same in every mode.

References
----------
C. Van Loan, "Computing integrals involving the matrix exponential", IEEE TAC 23(3), 1978 (the
augmented exponential of a held input).  R. T. Farouki, "The Bernstein polynomial basis: a
centennial retrospective", CAGD 29(6), 2012 (products and convex-hull property).  N. J. Higham,
*Functions of Matrices*, SIAM 2008, sec. 10.1 (Taylor remainder bound).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from itertools import combinations
from typing import Any

import numpy as np

from lmisafe.linalg import Bounded
from lmisafe.linalg import matmul as mm

__all__ = [
    "SampledCover",
    "cover_size",
    "cover_work",
    "default_rule",
    "input_scale",
    "input_weights",
    "point_degrees",
    "sampled_cover",
    "state_scale",
    "upper_sqrt",
]

#: Taylor remainder the default degree aims for at the full period (absolute, 2-norm).
REMAINDER_TOL = 1e-10
#: Chord error the default grid aims for (relative to the plant's scale ||X||).
CHORD_TOL = 2e-3
MIN_GRID, MAX_GRID = 4, 256
#: Between samples the Taylor remainder is kept below this fraction of the chord bound.
BETWEEN_FRACTION = 0.02
MAX_DEGREE = 60
#: At most this many Bernstein matrices per grid point; beyond (many vertices, a large
#: ||M|| T), the N vertex matrices C_(p e_i) and a radius for the rest (:func:`_reduce`).
MAX_FULL = 40
#: At most this many matrix products to build a cover (:func:`cover_work`).
MAX_WORK = 300_000


# --------------------------------------------------------------------------- arithmetic


def _kind(x: Any) -> str:
    if isinstance(x, Fraction):
        return "exact"
    if isinstance(x, Bounded):
        return "bounded"
    return "float"


def _const(kind: str, num: int, den: int = 1) -> Any:
    """num/den as a constant of the arithmetic (floats for the design)."""
    return num / den if kind == "float" else Fraction(num, den)


def upper_sqrt(x: Any) -> Any:
    """A number >= sqrt(x) in x's arithmetic (x >= 0): a rational checked exactly, a
    :class:`Bounded` with no error rounded up past sqrt(value + error), or a float."""
    if isinstance(x, Fraction):
        if x <= 0:
            return Fraction(0)
        r = Fraction(math.nextafter(math.sqrt(float(x)), math.inf))
        while r * r < x:
            r *= Fraction(1_000_001, 1_000_000)
        return r
    if isinstance(x, Bounded):
        hi = math.nextafter(max(x.v, 0.0) + x.e, math.inf)
        if not math.isfinite(hi):
            return Bounded(math.inf, math.inf)
        up = math.nextafter(math.nextafter(math.sqrt(hi), math.inf), math.inf)
        return Bounded(up, 0.0)
    return math.sqrt(max(float(x), 0.0)) * (1 + 1e-12)


def _sumsq(M: np.ndarray) -> Any:
    vals = list(np.asarray(M).ravel())
    out = vals[0] * vals[0]
    for v in vals[1:]:
        out = out + v * v
    return out


def _upper_max(xs: Sequence[Any]) -> Any:
    """The largest of numbers that are exact in their arithmetic (Fractions, Bounded with no
    error, floats): ordering by value is then exact."""
    return max(xs, key=lambda x: float(x.v if isinstance(x, Bounded) else x))


def tail_bound(t: Any, p: int) -> Any:
    """sum_(k > p) t^k / k! <= t^(p+1)/(p+1)! * (p+2)/(p+2-t), for 0 <= t < p + 2 (ratio of
    consecutive terms at most t/(p+2)); ValueError when t >= p + 2."""
    kind = _kind(t)
    if float(t.v + t.e if isinstance(t, Bounded) else t) >= p + 2:
        raise ValueError(f"Taylor degree {p} too low for ||M|| tau = {float(t):.3g}")
    term = t ** (p + 1) if kind != "bounded" else _pow(t, p + 1)
    term = term * _const(kind, 1, math.factorial(p + 1))
    return term * _const(kind, p + 2) / (_const(kind, p + 2) - t)


def _pow(x: Any, k: int) -> Any:
    out = x * 0 + 1
    for _ in range(k):
        out = out * x
    return out


def exp_upper(x: Any) -> Any:
    """An upper bound on e^x (x >= 0): its Taylor polynomial plus :func:`tail_bound`."""
    kind = _kind(x)
    q = max(4, math.ceil(2 * float(x)) + 2)
    term = x * 0 + 1
    out = term
    for k in range(1, q + 1):
        term = term * x * _const(kind, 1, k)
        out = out + term
    return out + tail_bound(x, q)


# --------------------------------------------------------------------------- the rule


def input_scale(A: Sequence[Any], B: Sequence[Any]) -> int | Fraction:
    """The power of two c <= 1 by which the cover scales the input column, [A, B] -> [A, B c],
    so that ||B c|| <= ||A|| (exp([[A, B c], [0, 0]] tau) = X diag(I, c) stacked on [0, I]:
    the same cover, mapped back exactly; the remainder and chord bounds, which grow with
    ||M||, no longer grow with an input whose units make B large; c = 1 when ||B|| <= ||A||,
    since a smaller c would shrink ||M|| little and inflate ||[[W, 0], [R/c, Y/c]]||)."""
    a = max(float(np.sqrt(np.sum(np.asarray(np.vectorize(float)(x), dtype=float) ** 2))) for x in A)
    b = max(float(np.sqrt(np.sum(np.asarray(np.vectorize(float)(x), dtype=float) ** 2))) for x in B)
    if not (a > 0 and b > 0 and math.isfinite(a / b)):
        return 1
    if b <= a:
        return 1
    return Fraction(1, 2 ** min(200, math.ceil(math.log2(b / a))))


def state_scale(S: Any, s: Any) -> list[int | Fraction]:
    """Powers of two e_i ~ 1/sqrt(S_ii / s): the state scaling E = diag(e) in which the cover
    is computed, close to the design's balanced coordinates (T'(S/s)T = I), so that design
    and verify bound the same cover in about the same units (float64 rule; a choice, not a
    bound)."""
    out: list[int | Fraction] = []
    for i in range(len(S)):
        d = float(S[i][i]) / float(s)
        k = 0 if not (d > 0 and math.isfinite(d)) else round(-0.5 * math.log2(d))
        k = max(-200, min(200, k))
        out.append(2**k if k >= 0 else Fraction(1, 2**-k))
    return out


def input_weights(u_max: Any) -> list[int | Fraction]:
    """Powers of two d_j ~ mu_0(j): the weights of the inputs in the margin of the
    perturbed LMIs (:mod:`lmisafe.methods.sd_theorem4`), close to the design's balanced
    input units (u = D u~, D = diag(u_max)), so that design and verify ask the same margin
    (float64 rule; a choice, not a bound)."""
    out: list[int | Fraction] = []
    for u in u_max:
        d = float(u)
        k = 0 if not (d > 0 and math.isfinite(d)) else round(math.log2(d))
        k = max(-200, min(200, k))
        out.append(2**k if k >= 0 else Fraction(1, 2**-k))
    return out


def _scaled(B: Sequence[Any], c: int | Fraction, kind: str) -> list[Any]:
    if c == 1:
        return list(B)
    cc = float(c) if kind == "float" else c  # a power of two: exact in every arithmetic
    return [np.asarray(b) * cc for b in B]


def _float_mu(A: Sequence[Any], B: Sequence[Any]) -> float:
    return max(
        math.sqrt(
            float(np.sum(np.asarray(a, dtype=float) ** 2) + np.sum(np.asarray(b, dtype=float) ** 2))
        )
        for a, b in zip(A, B, strict=True)
    )


def _float_tail(t: float, p: int) -> float:
    if t >= p + 2:
        return math.inf
    if not t:
        return 0.0
    log_term = (p + 1) * math.log(t) - math.lgamma(p + 2)
    return math.exp(min(log_term, 700.0)) * (p + 2) / (p + 2 - t)


def _degree_for(t: float, target: float) -> int:
    p = max(0, math.ceil(t) - 1)
    while p < MAX_DEGREE and _float_tail(t, p) > target:
        p += 1
    return p


def default_rule(A: Sequence[np.ndarray], B: Sequence[np.ndarray], step: float) -> tuple[int, int]:
    """(Taylor degree at T, number of grid sub-intervals) for a sampled model: the smallest
    degree whose remainder bound is below :data:`REMAINDER_TOL`, the smallest power-of-two
    grid whose chord bound (h^2/8) mu^2 ||X|| is below :data:`CHORD_TOL` ||X|| (float64; a
    choice of cover, not a bound: verify recomputes every bound); mu of [A, B c]
    (:func:`input_scale`)."""
    mu = _float_mu(A, _scaled(B, input_scale(A, B), "float"))
    degree = max(1, _degree_for(mu * step, REMAINDER_TOL))
    grid = MIN_GRID
    while grid < MAX_GRID and (step / grid) ** 2 / 8 * mu * mu > CHORD_TOL:
        grid *= 2
    return degree, grid


def point_degrees(
    A: Sequence[Any], B: Sequence[Any], step: float, degree: int, grid: int
) -> list[int]:
    """The Taylor degree at each grid point tau_j = j T / grid: ``degree`` at T (the
    samples' cover); between samples the smallest whose float remainder bound is at most
    :data:`BETWEEN_FRACTION` of the chord bound (h^2/8) mu^2 (which dominates there: a higher
    degree would only add cover matrices), and never below the remainder of ``degree`` at T
    (0 at tau = 0, where X = [I, 0]); mu of [A, B c] (:func:`input_scale`)."""
    mu = _float_mu(A, _scaled([np.asarray(b, dtype=float) for b in B], input_scale(A, B), "float"))
    chord = (step / grid) ** 2 / 8 * mu * mu
    target = max(_float_tail(mu * step, degree), BETWEEN_FRACTION * chord, 1e-300)
    out = [0]
    for j in range(1, grid + 1):
        out.append(min(degree, max(1, _degree_for(mu * step * j / grid, target))))
    return out


def cover_work(n_vertices: int, degrees: Sequence[int], degree: int) -> int:
    """Matrix products the cover's Horner recursions take: N (C(p + N, N) - 1) per grid point
    and for the samples' degree (what bounds verify's time on a file's time.degree/grid)."""
    N = n_vertices
    return sum(N * (math.comb(p + N, N) - 1) for p in [*degrees, degree])


def cover_size(n_vertices: int, degrees: Sequence[int]) -> int:
    """The number of cover matrices over the grid (C(p + N - 1, N - 1) per point, N where
    that exceeds :data:`MAX_FULL`)."""
    counts = (math.comb(p + n_vertices - 1, n_vertices - 1) for p in degrees)
    return sum(c if c <= MAX_FULL else n_vertices for c in counts)


# --------------------------------------------------------------------------- the cover


def _multi(N: int, d: int) -> list[tuple[int, ...]]:
    """Multi-indices beta in N^N with |beta| = d (stars and bars)."""
    out = []
    for bars in combinations(range(d + N - 1), N - 1):
        prev, beta = -1, []
        for b in bars:
            beta.append(b - prev - 1)
            prev = b
        beta.append(d + N - 2 - prev)
        out.append(tuple(beta))
    return out


def bernstein_taylor(
    A: Sequence[np.ndarray], B: Sequence[np.ndarray], tau: Any, p: int
) -> list[tuple[tuple[int, ...], np.ndarray]]:
    """(beta, C_beta) of the degree-p Taylor polynomial of X(tau, alpha) in Bernstein form
    (module docstring), in the arithmetic of the inputs."""
    N = len(A)
    n, m = B[0].shape
    kind = _kind(np.asarray(A[0]).ravel()[0])
    zero, one = _const(kind, 0), _const(kind, 1)
    dtype = float if kind == "float" else object
    E = np.full((n, n + m), zero, dtype=dtype)
    for i in range(n):
        E[i, i] = one
    pads = []
    for Bi in B:
        P = np.full((n, n + m), zero, dtype=dtype)
        P[:, n:] = Bi
        pads.append(P)
    coef: dict[tuple[int, ...], np.ndarray] = {(0,) * N: E}
    for d in range(1, p + 1):
        k = p - d + 1
        prods = {g: [mm(A[i], x) + pads[i] for i in range(N)] for g, x in coef.items()}
        scale = tau * _const(kind, 1, k)
        new: dict[tuple[int, ...], np.ndarray] = {}
        for beta in _multi(N, d):
            acc: Any = None
            for i in range(N):
                if beta[i]:
                    g = (*beta[:i], beta[i] - 1, *beta[i + 1 :])
                    term = prods[g][i] * _const(kind, beta[i], d)
                    acc = term if acc is None else acc + term
            new[beta] = E + acc * scale
        coef = new
    return sorted(coef.items())


@dataclass(frozen=True)
class SampledCover:
    """The cover of X(tau, alpha) = [Phi, Gamma](tau, alpha) over the simplex and [0, T].

    Attributes
    ----------
    taus : list
        tau_j = j T / G, j = 0..G.
    degrees : list of int
        The Taylor degree at each tau_j (between samples, :func:`point_degrees`).
    points : list of list of ndarray
        The C_beta(tau_j) (n_x x (n_x + n_u)), per grid point.
    remainders : list
        eps_R(tau_j), the Taylor remainder bound at tau_j (2-norm).
    between_radius : list
        The radius for the conditions between samples at tau_j (module docstring).
    mu : number
        The bound max_i ||M_i||_F >= ||M(alpha)||_2.
    """

    taus: list[Any]
    degrees: list[int]
    points: list[list[np.ndarray]]
    remainders: list[Any]
    between_radius: list[Any]
    mu: Any
    #: The C_beta(T) at the full degree: the cover of the sampled plant [Phi(T), Gamma(T)].
    sample: list[np.ndarray]
    #: eps_R(T) at the full degree.
    sample_radius: Any
    #: The power of two c of :func:`input_scale`: the radii bound perturbations E_c of
    #: [Phi, Gamma c]; a perturbation of [Phi, Gamma] is E_c diag(I, 1/c).
    input_scale: int | Fraction = 1
    #: The powers of two e_i of the state scaling E = diag(e) the cover was computed in.
    state_scale: Sequence[int | Fraction] = ()


def _reduce(
    items: list[tuple[tuple[int, ...], np.ndarray]], kind: str
) -> tuple[list[np.ndarray], Any]:
    """The N vertex matrices C_(p e_i) and rho >= max_beta ||C_beta - sum_i (beta_i/p)
    C_(p e_i)||_F: the degree-p Bernstein coefficients of the affine map alpha ->
    sum_i alpha_i C_(p e_i) are sum_i (beta_i/p) C_(p e_i) (degree elevation), so
    F_p(alpha) - sum_i alpha_i C_(p e_i) = sum_beta b_beta(alpha) (C_beta - lin_beta) has norm
    at most rho: conv{C_beta} lies in conv{C_(p e_i)} plus a ball of radius rho."""
    coef = dict(items)
    beta0 = items[0][0]
    N, p = len(beta0), sum(beta0)
    verts = [coef[tuple(p if k == i else 0 for k in range(N))] for i in range(N)]
    gaps = []
    for beta, C in items:
        lin = C * _const(kind, 0)
        for i in range(N):
            if beta[i]:
                lin = lin + verts[i] * _const(kind, beta[i], p)
        gaps.append(upper_sqrt(_sumsq(C - lin)))
    return verts, _upper_max(gaps)


def sampled_cover(
    A: Sequence[np.ndarray],
    B: Sequence[np.ndarray],
    step: Any,
    degree: int,
    grid: int,
    *,
    state_scale: Sequence[int | Fraction] | None = None,
) -> SampledCover:
    """The cover of the module docstring, in the arithmetic of A, B and ``step`` (float64,
    Bounded or Fraction).  ValueError when ``degree`` is too low for ||M|| T (the remainder
    bound needs mu T < degree + 2).

    ``state_scale``: powers of two e_i (:func:`state_scale`); the cover is computed for
    E^-1 A E, E^-1 B c (E = diag(e)) and mapped back exactly, and its radii bound
    perturbations E_E with [Phi, Gamma] perturbed by E E_E diag(E^-1, 1/c)."""
    kind = _kind(np.asarray(A[0]).ravel()[0])
    n = A[0].shape[0]
    e = [1] * n if state_scale is None else list(state_scale)
    ef = [float(x) for x in e] if kind == "float" else [Fraction(x) for x in e]
    if any(x != 1 for x in e):  # E^-1 A E, E^-1 B: entries times powers of two (exact)
        A = [
            np.array(
                [[a[i, j] * (ef[j] / ef[i]) for j in range(n)] for i in range(n)], dtype=a.dtype
            )
            for a in (np.asarray(x) for x in A)
        ]
        B = [
            np.array(
                [[b[i, j] / ef[i] for j in range(b.shape[1])] for i in range(n)], dtype=b.dtype
            )
            for b in (np.asarray(x) for x in B)
        ]
    floatA = [np.asarray(np.vectorize(float)(a), dtype=float) for a in A]
    floatB = [np.asarray(np.vectorize(float)(b), dtype=float) for b in B]
    degrees = point_degrees(floatA, floatB, float(step), degree, grid)
    c = input_scale(floatA, floatB)
    B = _scaled(B, c, kind)  # the cover of [Phi, Gamma c]; mapped back at the end
    work = cover_work(len(A), degrees, degree)
    if work > MAX_WORK:
        raise ValueError(
            f"cover too large: {work} matrix products for {len(A)} vertices, degree {degree}, "
            f"grid {grid} (at most {MAX_WORK}; a smaller time.step or time.grid)"
        )
    mu = _upper_max(
        [upper_sqrt(_sumsq(a) + _sumsq(b)) for a, b in zip(A, B, strict=True)]  # ||M_i||_F
    )
    taus = [step * _const(kind, j, grid) for j in range(grid + 1)]
    points, rems, sizes = [], [], []
    for tau, p in zip(taus, degrees, strict=True):
        if p > 0 and float(mu) * float(tau) >= p + 2:
            raise ValueError(f"Taylor degree {p} too low for ||M|| tau = {float(mu * tau):.3g}")
        items = bernstein_taylor(A, B, tau, p)
        pts = [C for _, C in items]
        rem = tail_bound(mu * tau, p) if p > 0 else tau * 0
        sizes.append(_upper_max([upper_sqrt(_sumsq(C)) for C in pts]))
        if len(pts) > MAX_FULL:  # the vertices' Taylor polynomials and the gap to them
            pts, rho = _reduce(items, kind)
            rem = rem + rho
        points.append(pts)
        rems.append(rem)
    h = step * _const(kind, 1, grid)
    grow = exp_upper(mu * h)
    chord_scale = h * h * mu * mu * _const(kind, 1, 8) * grow
    intervals = []
    for g in range(grid):
        # the sum bounds the larger remainder (one formula in every arithmetic, so the
        # float check encloses exactly the matrix the exact check decides)
        worst = rems[g] + rems[g + 1]
        intervals.append(worst + chord_scale * (sizes[g] + rems[g]))
    radius = []
    for j in range(grid + 1):
        adj = [intervals[g] for g in (j - 1, j) if 0 <= g < grid]
        radius.append(adj[0] if len(adj) == 1 else adj[0] + adj[1])
    if degree == degrees[-1]:
        sample, sample_rem = points[-1], rems[-1]
    else:
        items = bernstein_taylor(A, B, step, degree)
        sample = [C for _, C in items]
        sample_rem = tail_bound(mu * step, degree)
        if len(sample) > MAX_FULL:
            sample, rho = _reduce(items, kind)
            sample_rem = sample_rem + rho
    inv = 1 / float(c) if kind == "float" else 1 / Fraction(c)

    def back(C: np.ndarray) -> np.ndarray:  # E [Phi_E, Gamma_E c] diag(E^-1, 1/c), exactly
        out = C.copy()
        for i in range(n):
            for j in range(C.shape[1]):
                f = ef[i] * (inv if j >= n else 1 / ef[j])
                if f != 1:
                    out[i, j] = C[i, j] * f
        return out

    points = [[back(C) for C in pts] for pts in points]
    sample = [back(C) for C in sample]
    return SampledCover(taus, degrees, points, rems, radius, mu, sample, sample_rem, c, e)
