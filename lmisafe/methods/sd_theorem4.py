"""``sd-theorem4``: sampled-data Theorem 4, certified at the samples AND between them.

The continuous plant x' = A(alpha) x + B(alpha) u (alpha constant in the simplex) under the
sampled-and-held controller u(t) = sat(K x(kT)) on [kT, (k+1)T) (``time: {kind: sampled,
step: T}``).  With X(tau, alpha) = [Phi, Gamma](tau, alpha) the top rows of
exp([[A, B], [0, 0]] tau) (:mod:`lmisafe.model.sampled`),

    x(kT + tau) = Phi(tau) x_k + Gamma(tau) sat(K x_k),  tau in [0, T],

and x_(k+1) = x(kT + T).  Writing psi = sat(K x) - K x (the sign of ``dt-theorem4``), both are
L [x; psi] with L = [Phi + Gamma K, Gamma] = X J, J = [[I, 0], [K, I]].

Variables: W = W' > 0, Y > 0 diagonal, Z, R (n_u x n_x) as in ``dt-theorem4`` (K = R W^-1,
G = Z W^-1, T = Y^-1, B = E(W^-1, 1)), and nu >= ||J_E L^-1||_2 (an LMI; see "Units" below,
J_E L^-1 = [[W, 0], [R, Y]] when E = D = I, c = 1).  LMIs:

* (sd-26) at every cover matrix C_beta = [Phi_beta, Gamma_beta] of X(T, alpha):
  Q(C_beta) ⪰ r_T nu diag(E^2, D^2, E^2) + margin I, Q = (dt-26)(Phi_beta, Gamma_beta);
* (sd-S) at every cover matrix of X(tau_j, alpha), j = 0..G:
  Q_S(C_beta) = [[W, Z', F'S], [Z, 2Y, (Gamma Y)'S], [S F, S Gamma Y, s S]]
  ⪰ r_j nu diag(E^2, D^2, S E^2 S) + margin I, F = Phi W + Gamma R;
* (27) [[W, (R - Z)_(j)'], [*, mu_0(j)^2]] > 0 and the exact containments h H^-1 ⪯ W ⪯ s S^-1.

Derivation
----------
*Sector.*  (27) gives B ⊆ D_u(G), where Lemma 1 gives psi'T(psi + G x) <= 0 (9).

*Samples.*  (dt-26) at (Phi, Gamma) is, by congruence with diag(P, T, I) and a Schur complement
on W, V(x+) - V(x) - 2 psi'T(psi + G x) < 0 with x+ = Phi x + Gamma sat(K x), V = x'Px
(``dt-theorem4``'s (a)).  It is affine in (Phi, Gamma): its third block row is
[F, Gamma Y] = [Phi, Gamma] [[W, 0], [R, Y]] = X J_W.  So (i) holding at every C_beta it holds
on conv{C_beta} (lambda_min is concave), and (ii) a perturbation X -> X + E with
||E||_2 <= r changes the matrix by [[0, (E J_W)'], [E J_W, 0]] (in the third block row and
column), of 2-norm ||E J_W|| <= r ||J_W||_2 <= r nu; by Weyl's inequality
lambda_min(Q(C + E)) >= lambda_min(Q(C)) - r nu > 0.  The cover of the module
:mod:`lmisafe.model.sampled` puts X(T, alpha) in conv{C_beta} + {||E|| <= r_T} for every
alpha: (a) holds for the true sampled plant at every alpha, and B = E(W^-1, 1) is invariant at
the samples.

*Between samples.*  For x in B and tau in [0, T], z = x(kT + tau) = L(tau)[x; psi].  The
S-procedure with the sector multiplier: if Psi - L'(S/s)L ⪰ 0 with Psi = [[P, G'T], [T G, 2T]],
then z'(S/s)z <= x'Px + 2 psi'T(psi + G x) <= x'Px <= 1.  By congruence with diag(W, Y) and a
Schur complement on s S^-1 (then congruence with diag(I, I, S): no inverse), that is
Q_S(X) ⪰ 0, affine in X with third block row S X J_W: as above, at every C_beta(tau_j) with
the margin r_j ||S||_F nu (||S E J_W|| <= ||S||_F r_j nu), and the cover puts X(tau, alpha),
tau in [0, T], in the hull of the C_beta of a grid point next to tau plus a ball of radius
r_j.  Hence the trajectory stays in S between samples (at tau = 0 too).

*Units.*  The scalar margin r nu above is for E = D = I, c = 1.  In general the cover is
computed in power-of-two units (:func:`lmisafe.model.sampled.state_scale` E ~ (S/s)^-1/2,
:func:`~lmisafe.model.sampled.input_scale` c <= 1) and its radii r bound perturbations E_E
with [Phi, Gamma] + E E_E diag(E^-1, 1/c); the third block row then moves by E E_E J_E
((sd-S): S E E_E J_E), J_E = [[E^-1 W, 0], [R/c, Y/c]].  With L = diag(E, D), D = diag of
powers of two ~ mu_0 (:func:`~lmisafe.model.sampled.input_weights`), and
nu >= ||J_E L^-1||_2: 2 w'(S) E E_E J_E u >= -r nu (|L u|^2 + |E (S) w|^2), i.e. the
perturbation is at least -r nu diag(E^2, D^2, E^2) (resp. diag(E^2, D^2, S E^2 S)) in the
order of the quadratic forms: the margin matrices above.  They are the congruence images of
r nu I in coordinates x = E x~, u = D u~, which are (up to powers of two) the design's
balanced ones: design (balanced) and verify (the user's units) ask the same condition.

*What is certified.*  For every x(0) in I = E(H, h) and every constant alpha in the simplex
(also alpha piecewise constant over the hold periods: the conditions share W, G, T), the
continuous plant with u held stays in S at every t >= 0 and x(kT) stays in B = E(W^-1, 1), along
which x(kT)'P x(kT) decreases strictly.  Nothing is claimed for alpha varying within a period.

Verification (W-coordinates, no inverse; no solver number trusted): p = 1, W > 0, Y diagonal
> 0, R := K W from the stored K and W (exactly in exact mode), the cover and its radii
recomputed from the embedded problem (A_i, B_i, T, time.degree, time.grid) in the check's own
arithmetic, nu := a little above the float 2-norm of J_W = [[W, 0], [R, Y]] (a choice of
verify's, proved by [[nu I, J_W'], [J_W, nu I]] ⪰ 0), and (sd-26), (sd-S), (27), I ⊆ B
(W ⪰ h H^-1), B ⊆ S (W ⪯ s S^-1).  The certificate's barrier.P (what simulate and plot read)
is checked against W: E(P, 1) ⊆ B ([[P, I], [I, W]] ⪰ 0) and P ⪯ (1 + 1e-6) W^-1
((1 + 1e-6) W - W P W ⪰ 0).

References
----------
Lacerda & Silva, Theorem 4, Lemma 1; J. M. Gomes da Silva Jr. and S. Tarbouriech, IEEE TAC
50(1), 2005 (the sector condition); T. Chen and B. Francis, *Optimal Sampled-Data Control
Systems*, Springer 1995 (the held input); H. Fujioka, "Stability analysis of systems with
aperiodic sample-and-hold devices", Automatica 45(3), 2009 (polytopic covers of sampled
plants, norm-bounded remainders).
"""

from __future__ import annotations

import operator
from collections.abc import Mapping
from fractions import Fraction
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe.errors import InputError
from lmisafe.linalg import matmul as mm
from lmisafe.methods import DESIGNS, SAMPLED, USES, Field, Method, register
from lmisafe.methods.claims import over_alpha
from lmisafe.methods.conditions import (
    Condition,
    initial_conditions_W,
    is_exact,
    safe_conditions_W,
    scalar,
    sym,
)
from lmisafe.methods.containment import BARRIER_FIELDS, GAIN_FIELD, SET_MONOTONE
from lmisafe.methods.dt_theorem4 import dt26_blocks
from lmisafe.methods.pd_dilated import _is_one
from lmisafe.methods.theorem4 import add_input_region, add_sector_multiplier, diagonal_condition
from lmisafe.model.sampled import (
    SampledCover,
    cover_size,
    default_rule,
    input_weights,
    point_degrees,
    sampled_cover,
    state_scale,
)

if TYPE_CHECKING:
    from lmisafe.methods.formulation import AuxSolve, Formulation
    from lmisafe.model.problem import Problem

__all__ = ["conditions", "formulate", "solver_size"]
#: P may exceed W^-1 by this relative amount (barrier.P is what simulate and plot read).
P_TOL = Fraction(1, 10**6)
#: The design's radii are inflated by this factor (float64 cover; verify recomputes them).
DESIGN_PAD = 1.05

FIELDS = {
    "K": GAIN_FIELD,
    "W": Field("barrier.W", ("nx", "nx"), symmetric=True, units=("x", "x")),
    **BARRIER_FIELDS,
    "Z": Field("multipliers.Z", ("nu", "nx"), units=("u", "x")),
    "Y": Field("multipliers.Y", ("nu", "nu"), units=("u", "u")),
}
#: Information (not read by the verifier).
VARIABLES = {
    "R": Field("variables.R", ("nu", "nx"), units=("u", "x")),
}


def _nu_of(J: np.ndarray, one: Any) -> Any:
    """A number a little above the float spectral norm of J (a choice, proved by an LMI)."""
    Jf = np.vectorize(float)(J).astype(float)
    nu = float(np.linalg.norm(Jf, 2)) * (1 + 1e-9) + 1e-300
    return Fraction(nu) * one if isinstance(one, Fraction) else one * Fraction(nu)


def _cover_of(v: Mapping[str, Any]) -> SampledCover:
    step, degree, grid = v["sampled"]
    e = state_scale(v["S"], v["s"])
    return sampled_cover(v["A"], v["B"], step, int(float(degree)), int(float(grid)), state_scale=e)


def conditions(v: Mapping[str, Any]) -> list[Condition]:
    """The conditions of ``sd-theorem4`` (module docstring, "Verification")."""

    K, W, P, p, Z, Y = v["K"], v["W"], v["P"], v["p"], v["Z"], v["Y"]
    S, s, u = v["S"], v["s"], v["u_max"]
    n, nu = W.shape[0], K.shape[0]
    one = 1 + 0 * p
    exact = is_exact(W)
    I = np.eye(n, dtype=object) * one
    R = mm(K, W)
    out = [
        Condition("p = 1", "12", "scalar", scalar(one if _is_one(p) else -one)),
        Condition("W > 0", "12", "lmi", sym(W)),
        diagonal_condition(Y),
        Condition("Y > 0", "9", "lmi", sym(Y)),
    ]
    try:
        cover = _cover_of(v)
    except ValueError as exc:  # time.degree too low for the plant, or a cover too large
        bad = scalar(-one)
        return [*out, Condition(f"cover ({exc})", "sd-cover", "scalar", bad)]
    # The cover's radii r bound perturbations E_E with [Phi, Gamma] + E E_E diag(E^-1, 1/c)
    # (E = diag(e), c: the cover's state and input scales).  The third block row of (sd-26)
    # moves by E E_E J_E, of (sd-S) by S E E_E J_E, J_E = [[E^-1 W, 0], [R/c, Y/c]]; with
    # L = diag(E, D) (D = diag(d), the input weights) and nu >= ||J_E L^-1||_2,
    # 2 w'(S) E E_E J_E u >= -r nu (|L u|^2 + |E (S) w|^2): each LMI is checked with the
    # margin matrix r nu diag(E^2, D^2, E^2), resp. r nu diag(E^2, D^2, S E^2 S).
    # nu: verify's own choice (the float spectral norm, rounded up), proved by an LMI.
    ic = Fraction(1) / Fraction(cover.input_scale)
    e = [Fraction(x) for x in cover.state_scale]
    Einv = np.diag(np.array([1 / x for x in e], dtype=object)) * one
    E2 = np.diag(np.array([x * x for x in e], dtype=object)) * one
    dl = [Fraction(x) for x in input_weights(u)]
    Dinv = np.diag(np.array([1 / x for x in dl], dtype=object)) * one
    D2 = np.diag(np.array([x * x for x in dl], dtype=object)) * one
    J = np.block(
        [
            [mm(Einv, mm(W, Einv)), np.zeros((n, nu), dtype=object) * one],
            [mm(R, Einv) * ic, mm(Y, Dinv) * ic],
        ]
    )
    nu_b = _nu_of(J, one)
    eye_j = np.eye(n + nu, dtype=object) * one
    out.append(
        Condition(
            "nu >= ||[[E^-1 W E^-1, 0], [R E^-1/c, Y/c]]||_2",
            "sd-nu",
            "semantic",
            sym(np.block([[eye_j * nu_b, J.T], [J, eye_j * nu_b]])),
            strict=False,
        )
    )
    zn = np.zeros((n, nu), dtype=object) * one
    zu = D2
    zz = np.zeros((n, n), dtype=object) * one

    def margin_matrix(last: np.ndarray) -> np.ndarray:
        return np.block([[E2, zn, zz], [zn.T, zu, zn.T], [zz, zn, last]])

    m_sample = margin_matrix(E2)
    m_between = margin_matrix(mm(S, mm(E2, S)))
    for b, C in enumerate(cover.sample):
        M = np.block(dt26_blocks(C[:, :n], C[:, n:], W, R, Y, Z, mm))
        c = cover.sample_radius * nu_b
        out.append(Condition(f"(sd-26) vertex {b + 1}", "sd-26", "lmi", sym(M - m_sample * c)))
    for j, (pts, r) in enumerate(zip(cover.points, cover.between_radius, strict=True)):
        c = r * nu_b
        for b, C in enumerate(pts):
            M = np.block(dt26_blocks(C[:, :n], C[:, n:], W, R, Y, Z, mm, left=S, last=s * S))
            out.append(
                Condition(
                    f"(sd-S) tau {j}/{len(cover.taus) - 1} vertex {b + 1}",
                    "sd-S",
                    "lmi",
                    sym(M - m_between * c),
                )
            )
    for j in range(nu):
        d = (R - Z)[j : j + 1, :]
        M = np.block([[W, d.T], [d, scalar(u[j] * u[j])]])
        if exact:
            M = M.astype(object)
        out.append(Condition(f"(27) input {j + 1}", "27", "lmi", sym(M)))
    out += initial_conditions_W(v, W, "I ⊆ B")
    out += safe_conditions_W(v, W, "B ⊆ S")
    # barrier.P, what simulate and plot read: E(P, 1) ⊆ B and P ⪯ (1 + tol) W^-1
    out.append(
        Condition("E(P, 1) ⊆ B", "P", "semantic", sym(np.block([[P, I], [I, W]])), strict=False)
    )
    close = W * (one + P_TOL) - mm(W, mm(P, W))
    out.append(Condition("P ⪯ (1 + 1e-6) W^-1", "P", "semantic", sym(close), strict=False))
    return out


def formulate(problem: Problem) -> Formulation:
    """(sd-26), (sd-S), (27) and the exact containments in cvxpy (module docstring);
    objective from ``design.objective``."""
    import cvxpy as cp
    from scipy.linalg import block_diag as scipy_block_diag

    from lmisafe.methods.containment import add_containment
    from lmisafe.methods.formulation import Formulation, inv_sym, sym_value
    from lmisafe.methods.objectives import set_objective

    n, nu = problem.n_x, problem.n_u
    t = problem.time
    assert t.step is not None and t.degree is not None and t.grid is not None
    # the file's cover rule is for the user's coordinates; balanced ones may need a higher
    # degree (the design's cover is its own: verify recomputes the file's)
    degree = max(t.degree, default_rule(problem.A, problem.B, t.step)[0])
    try:
        cover = sampled_cover(
            list(problem.A),
            list(problem.B),
            t.step,
            degree,
            t.grid,
            state_scale=state_scale(problem.S, problem.s),
        )
    except ValueError as exc:  # a degree too low, or a cover too large to build
        raise InputError(
            "",
            source=problem.source,
            field="time",
            expected="a cover lmisafe can build",
            found=str(exc),
        ) from None
    f = Formulation(problem.method, problem)
    W = f.var("W", (n, n), symmetric=True)
    y = f.var("y", (nu,))
    Y = cp.diag(y)
    Z = f.var("Z", (nu, n))
    R = f.var("R", (nu, n))
    nu_v = f.var("nu")
    mu2 = f.param("mu2", (nu,), nonneg=True)
    # S as a constant where it multiplies the variables (a parameter there makes cvxpy's
    # compile several times slower); set_data refuses another S
    S_p = np.asarray(problem.S, dtype=float)
    sS_p = f.param("s_S", (n, n), symmetric=True)
    sets = add_containment(f, problem, W, level_below_one=True, reduced=True)
    ic = 1.0 / float(cover.input_scale)  # as in the conditions: J_E L^-1, margin matrices
    ev = np.array([float(x) for x in cover.state_scale])
    Ei = np.diag(1 / ev)
    dv = np.array([float(x) for x in input_weights(problem.u_max)])
    J = cp.bmat([[Ei @ W @ Ei, np.zeros((n, nu))], [(R @ Ei) * ic, (Y @ np.diag(1 / dv)) * ic]])
    E2 = np.diag(ev**2)
    ej = np.eye(n + nu)
    nu_lmi = cp.bmat([[nu_v * ej, J.T], [J, nu_v * ej]])
    f.lmi("nu >= ||J_E L^-1||_2", nu_lmi, strict=False, symmetric=True)

    def margin_matrix(last: np.ndarray) -> np.ndarray:
        return np.asarray(scipy_block_diag(E2, np.diag(dv**2), last))

    m_sample = margin_matrix(E2)
    m_between = margin_matrix(S_p @ E2 @ S_p)
    for b, C in enumerate(cover.sample):
        M = cp.bmat(dt26_blocks(C[:, :n], C[:, n:], W, R, Y, Z, operator.matmul))
        shift = (DESIGN_PAD * float(cover.sample_radius)) * nu_v
        f.lmi(f"(sd-26) vertex {b + 1}", M - shift * m_sample, symmetric=True)
    for j, (pts, r) in enumerate(zip(cover.points, cover.between_radius, strict=True)):
        for b, C in enumerate(pts):
            blocks = dt26_blocks(
                C[:, :n], C[:, n:], W, R, Y, Z, operator.matmul, left=S_p, last=sS_p
            )
            shift = (DESIGN_PAD * float(r)) * nu_v
            name = f"(sd-S) tau {j} vertex {b + 1}"
            f.lmi(name, cp.bmat(blocks) - shift * m_between, symmetric=True)
    add_input_region(f, W, R, Z, mu2)
    add_sector_multiplier(f, y, problem)
    set_objective(f, problem, W, sets.g)

    def set_data(pr: Problem) -> None:
        assert pr.u_max is not None
        sets.set_data(pr)
        mu2.value = np.asarray(pr.u_max, dtype=float) ** 2
        if not np.array_equal(np.asarray(pr.S, dtype=float), S_p):
            raise ValueError("sd-theorem4: the program was built for another S; rebuild it")
        sS_p.value = pr.s * np.asarray(pr.S, dtype=float)

    def extract(pr: Problem, _aux: AuxSolve | None) -> dict[str, Any]:
        Wv = sym_value(W.value)
        yv = np.asarray(y.value, dtype=float).reshape(-1)
        Zv = np.asarray(Z.value, dtype=float).reshape(nu, n)
        Rv = np.asarray(R.value, dtype=float).reshape(nu, n)
        K = np.linalg.solve(Wv, Rv.T).T
        out: dict[str, Any] = {
            "controller": {"K": K},
            # P a hair above W^-1 (the float inverse need not be >= W^-1): E(P, 1) ⊆ B
            "barrier": {"W": Wv, "P": inv_sym(Wv) * (1 + 1e-9), "p": 1.0},
            "multipliers": {"Z": Zv, "Y": np.diag(yv)},
            "variables": {"R": Rv},
        }
        return out

    return f.complete(problem, set_data, extract, sets.problem_changes)


def solver_size(problem: Problem) -> tuple[int, list[int]]:
    """(m, PSD cone orders): W, Y, Z, R, nu, h; one cone of order 2 n_x + n_u per cover
    matrix (the samples' and every grid point's), n_u of order n_x + 1 ((27)), two of order
    n_x (the containments)."""
    n, nu, N = problem.n_x, problem.n_u, problem.N
    t = problem.time
    assert t.step is not None and t.degree is not None and t.grid is not None
    degrees = point_degrees(list(problem.A), list(problem.B), t.step, t.degree, t.grid)
    count = cover_size(N, degrees) + cover_size(N, [t.degree])
    m = n * (n + 1) // 2 + 2 * n * nu + nu + 2
    return m, [2 * n + nu] * count + [n + 1] * nu + [n, n]


def certified(formulation: str, vertices: int) -> str:
    """The claim (module docstring, "What is certified")."""
    alpha = (
        over_alpha(vertices, True)
        if vertices <= 1
        else "and every alpha in the simplex constant over each hold period (constant alpha "
        "in particular; nothing is claimed for alpha varying within a period)"
    )
    return (
        f"For every initial state in I = E(H, h) {alpha}, the continuous plant x' = A(alpha) x + "
        "B(alpha) u with u(t) = sat(K x(kT)) held over each period T (sampled and held) "
        "stays in S at every time: at the sampling instants x(kT) stays in B = E(W^-1, 1), "
        "along which x'W^-1 x decreases strictly, and between them x(kT + tau)'S x(kT + tau) "
        "<= s for every tau in [0, T]; I ⊆ B ⊆ S and B ⊆ D_u(G), G = Z W^-1, where the sector "
        "condition (9) holds; E(P, 1) ⊆ B with P within 1e-6 of W^-1.  The sampled plant is "
        "covered rigorously (Taylor polynomial in Bernstein form plus a remainder bound, "
        "recomputed by verify)."
    )


register(
    Method(
        "sd-theorem4",
        "Sampled-data Theorem 4: (dt-26) at a rigorous cover of the sampled plant and the "
        "S-procedure between samples (held input, constant alpha)",
        FIELDS,
        conditions,
        formulate,
        certified,
        objectives=("max-trace", "max-logdet", "max-h", "feasibility"),
        formulations=("exact",),
        problem_requires=("saturation", "time"),
        label="SD Theorem 4 (samples and between)",
        gain=DESIGNS,
        saturation=USES,
        default_rank=0,
        monotone={**SET_MONOTONE},
        monotone_formulations=("exact",),
        solver_size=solver_size,
        variables=VARIABLES,
        time=SAMPLED,
        alpha_varying=False,
        gain_affine=False,  # the cover's norm bound nu (verify's own) is not affine in K
    )
)
