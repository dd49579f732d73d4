"""Conditions a certificate must satisfy, built as symmetric matrices that must be > 0.

Every method module (``methods/*``) lists its conditions with the builders here.  A builder
takes a *values* mapping (the certificate's numbers: float64 arrays, or object arrays of
:class:`~fractions.Fraction` for the exact check) and returns :class:`Condition` objects; the
verifier (``verify.py``) decides each sign, in float or exactly, with ``linalg.py``.

All conditions are stated in P-coordinates (P = W^-1, T = Y^-1, K = R W^-1, G = Z W^-1), the
statements the paper's proofs use, so that nothing from the solver's own coordinates is needed.
Matrix products go through :func:`lmisafe.linalg.matmul` (``mm``): ``@`` itself for
Fractions, one bounded float64 product for the float check.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from lmisafe.linalg import matmul as mm

__all__ = [
    "Condition",
    "containment_conditions",
    "face_conditions_P",
    "given_gain_condition",
    "initial_conditions_W",
    "lyapunov_block",
    "safe_conditions_W",
    "scalar",
    "sector_lmi",
    "slab_conditions",
]

Values = Mapping[str, Any]


@dataclass(frozen=True)
class Condition:
    """One condition: the symmetric matrix ``matrix`` must be positive definite (``strict``)
    or positive semidefinite.

    Attributes
    ----------
    name : str
        Human name with the paper's equation number and the vertex / input index, e.g.
        ``"(26) vertex 3"``.
    equation : str
        The equation it implements, e.g. ``"26"`` or ``"I ⊆ B"`` for a semantic check.
    kind : str
        ``lmi`` (a matrix inequality of the theorem), ``scalar`` (a scalar one),
        ``structure`` (a 1x1 stand-in for a structural requirement, e.g. T diagonal: minus
        the largest off-diagonal magnitude, or 1 when there is none) or ``semantic`` (what
        the theorem's conditions imply, checked directly).
    matrix : ndarray
        Square, symmetric; float64 or object (Fraction).
    strict : bool
        ``M > 0`` (True) or ``M >= 0`` (False).
    """

    name: str
    equation: str
    kind: str
    matrix: np.ndarray
    strict: bool = True


def is_exact(x: Any) -> bool:
    return isinstance(x, Fraction) or (isinstance(x, np.ndarray) and x.dtype == object)


def scalar(x: Any) -> np.ndarray:
    """A scalar as a 1x1 matrix (keeps Fractions exact and bounded floats bounded)."""
    out = np.empty((1, 1), dtype=float if isinstance(x, float | np.floating) else object)
    out[0, 0] = x
    return out


def sym(M: np.ndarray) -> np.ndarray:
    """The symmetric part; exact for Fraction arrays (halving is exact in rationals)."""
    if M.dtype == object:
        return (M + M.T) * Fraction(1, 2)
    return (M + M.T) / 2.0


def lyapunov_block(A: np.ndarray, B: np.ndarray, K: np.ndarray, P: np.ndarray) -> np.ndarray:
    """A_cl'P + P A_cl with A_cl = A + B K (the derivative of x'Px along (3))."""
    Acl = A + mm(B, K)
    return mm(Acl.T, P) + mm(P, Acl)


def sector_lmi(
    A: np.ndarray, B: np.ndarray, K: np.ndarray, P: np.ndarray, G: np.ndarray, T: np.ndarray
) -> np.ndarray:
    """Minus the matrix of (26) in P-coordinates (pre/post-multiplied by diag(P, T)):

    -[[A_cl'P + P A_cl, P B - G'T], [B'P - T G, -2T]], which must be > 0 (proof of Thm 4).
    """
    top = lyapunov_block(A, B, K, P)
    off = mm(P, B) - mm(G.T, T)
    M = np.block([[top, off], [off.T, -2 * T]])
    return -sym(M)


def containment_conditions(v: Values, P: np.ndarray, p: Any, tag: str = "") -> list[Condition]:
    """Semantic checks I ⊆ B and B ⊆ S for B = E(P, p), each exactly what it says.

    E(H, h) ⊆ E(P, p) iff H/h - P/p >= 0 and E(P, p) ⊆ E(S, s) iff P/p - S/s >= 0 (lossless
    S-procedure for centred ellipsoids).  Stated multiplied by h p > 0 and s p > 0 as
    p H - h P >= 0 and s P - p S >= 0, which needs no division, so a certificate with p = 0
    is rejected instead of crashing the exact check.  The equivalence needs p > 0, which
    (22) and sigma2 > 0 give; the verdict requires every condition.
    """
    H, h, S, s = v["H"], v["h"], v["S"], v["s"]
    suffix = f" {tag}" if tag else ""
    out = []
    points = v.get("I_points")
    n = H.shape[0]
    Pi = P[:n, :n]  # I x {0} ⊆ E(P, p) iff I ⊆ E(P_11, p) (lmisafe.model.loop)
    if points is None:
        out.append(
            Condition(f"I ⊆ B{suffix}", "I ⊆ B", "semantic", sym(p * H - h * Pi), strict=False)
        )
    else:  # a polytope: sqrt(h) v_j in E(P, p) iff p - h v_j'P v_j >= 0 (every vertex)
        for j in range(points.shape[0]):
            x = points[j : j + 1, :]
            quad = mm(mm(x, Pi), x.T)[0, 0]
            name = f"I ⊆ B{suffix} (vertex {j + 1} of I)"
            out.append(Condition(name, "I ⊆ B", "semantic", scalar(p - h * quad), strict=False))
    if v.get("S_given", True):
        out.append(
            Condition(
                f"B ⊆ S{suffix}", "B ⊆ S", "semantic", sym(s * P - p * lifted(S, P)), strict=False
            )
        )
    out += face_conditions_P(v, P, p, suffix)
    return out


def lifted(M: np.ndarray, like: np.ndarray) -> np.ndarray:
    """A set's n x n matrix as the N x N one of the closed loop's coordinates, zero on the
    controller's states (E'M E, E = [I 0]; :mod:`lmisafe.model.loop`); M itself when n = N."""
    n, N = M.shape[0], like.shape[0]
    if n == N:
        return M
    out = np.zeros((N, N), dtype=M.dtype) if M.dtype == object else np.zeros((N, N))
    if M.dtype == object:
        out[:, :] = 0 * M[0, 0]
    out[:n, :n] = M
    return out


def lifted_row(f: np.ndarray, like: np.ndarray) -> np.ndarray:
    """A face's row f (1 x n) as (f, 0) (1 x N)."""
    n, N = f.shape[1], like.shape[0]
    if n == N:
        return f
    out = np.zeros((1, N), dtype=f.dtype) if f.dtype == object else np.zeros((1, N))
    if f.dtype == object:
        out[:, :] = 0 * f[0, 0]
    out[:, :n] = f
    return out


def face_conditions_P(v: Values, P: np.ndarray, p: Any, suffix: str = "") -> list[Condition]:
    """B = E(P, p) inside each face f'x <= g of the safe set (:mod:`lmisafe.model.polyhedra`):
    max over B of f'x = sqrt(p f'P^-1 f) <= g, i.e. (Schur complement on P > 0, congruence
    with diag(I, p)) [[P, p f'], [p f, p g^2]] >= 0, as :func:`slab_conditions` states
    B ⊆ D_u."""
    F, g = v.get("S_faces_F"), v.get("S_faces_g")
    if F is None or g is None:
        return []
    labels = v.get("S_faces_labels") or [f"face {k + 1}" for k in range(len(g))]
    out = []
    exact = is_exact(P)
    for k in range(F.shape[0]):
        c = lifted_row(F[k : k + 1, :], P) * p
        M = np.block([[P, c.T], [c, scalar(p * (g[k] * g[k]))]])
        if exact:
            M = M.astype(object)
        name = f"B ⊆ S{suffix} ({labels[k]})"
        out.append(Condition(name, "B ⊆ S", "semantic", sym(M), strict=False))
    return out


def initial_conditions_W(v: Values, W: np.ndarray, name: str) -> list[Condition]:
    """I ⊆ E(W^-1, 1) for the problem's initial set: the ellipsoid's :func:`inner_condition`,
    or for a polytope W - h v_j v_j' >= 0 at every vertex (Schur complement of
    [[W, v_j], [v_j', 1/h]]; no inverse formed)."""
    h = v["h"]
    points = v.get("I_points")
    if points is None:
        n, N = v["H"].shape[0], W.shape[0]
        # I x {0} ⊆ E(W^-1, 1) iff W - h E'H^-1 E ⪰ 0, E = [I 0] (n x N)
        I = np.eye(n, N, dtype=object) * Fraction(1) if is_exact(W) else np.eye(n, N)
        return [inner_condition(W, h, v["H"], I, name)]
    out = []
    for j in range(points.shape[0]):
        x = lifted_row(points[j : j + 1, :], W)
        M = W - h * mm(x.T, x)
        out.append(
            Condition(f"{name} (vertex {j + 1} of I)", "I ⊆ B", "semantic", sym(M), strict=False)
        )
    return out


def safe_conditions_W(v: Values, W: np.ndarray, name: str) -> list[Condition]:
    """E(W^-1, 1) inside the problem's safe set: the ellipsoid's :func:`outer_condition`
    (when the file gives S) and g^2 - f'Wf >= 0 for each face (the support function of
    E(W^-1, 1) in the direction f is sqrt(f'Wf))."""
    out = []
    n = v["S"].shape[0]
    W = W[:n, :n]  # the projection of E(W^-1, 1) on the sets' coordinates (model.loop)
    if v.get("S_given", True):
        out.append(outer_condition(W, v["s"], v["S"], name))
    F, g = v.get("S_faces_F"), v.get("S_faces_g")
    if F is not None and g is not None:
        labels = v.get("S_faces_labels") or [f"face {k + 1}" for k in range(len(g))]
        for k in range(F.shape[0]):
            f = F[k : k + 1, :]
            quad = mm(mm(f, W), f.T)[0, 0]
            out.append(
                Condition(
                    f"{name} ({labels[k]})",
                    "B ⊆ S",
                    "semantic",
                    scalar(g[k] * g[k] - quad),
                    strict=False,
                )
            )
    return out


def slab_conditions(
    v: Values, P: np.ndarray, p: Any, K: np.ndarray, G: np.ndarray
) -> list[Condition]:
    """Semantic check B ⊆ D_u of (8): for each input j, max over E(P, p) of |(K-G)_j x|, which
    is sqrt(p c_j P^-1 c_j'), is at most mu_0(j), i.e. (Schur complement, congruence with
    diag(I, p)) [[P, p c_j'], [p c_j, p mu_0(j)^2]] >= 0 with c_j = (K - G)_(j)."""
    u = v["u_max"]
    out = []
    exact = is_exact(P)
    for j in range(K.shape[0]):
        c = (K - G)[j : j + 1, :] * p
        M = np.block([[P, c.T], [c, scalar(p * (u[j] * u[j]))]])
        if exact:
            M = M.astype(object)
        out.append(Condition(f"B ⊆ D_u input {j + 1}", "B ⊆ D_u", "semantic", sym(M), strict=False))
    return out


def set_conditions_p(v: Values, P: np.ndarray, p: Any, sigma1: Any, sigma2: Any) -> list[Condition]:
    """(22)-(25) of Theorem 4 (shared by Corollary 5) in P-coordinates.

    (22) p - sigma2 h > 0; (23) sigma1 s - p > 0; (24) <=> sigma2 H - P > 0 (Schur complement
    of W > 0); (25) <=> P - sigma1 S > 0 (Schur complement, then congruence with P); P > 0.
    """
    H, h, S, s = v["H"], v["h"], v["S"], v["s"]
    return [
        Condition("P > 0", "12", "lmi", sym(P)),
        Condition("sigma1 > 0", "23", "scalar", scalar(sigma1)),
        Condition("sigma2 > 0", "22", "scalar", scalar(sigma2)),
        Condition("(22) p - sigma2 h > 0", "22", "scalar", scalar(p - sigma2 * h)),
        Condition("(23) sigma1 s - p > 0", "23", "scalar", scalar(sigma1 * s - p)),
        Condition("(24) sigma2 H - P > 0", "24", "lmi", sym(sigma2 * H - P)),
        Condition("(25) P - sigma1 S > 0", "25", "lmi", sym(P - sigma1 * S)),
    ]


def given_gain_condition(K: np.ndarray, K_given: np.ndarray, one: Any) -> Condition:
    """The certificate's K must be the problem's K exactly (problem P1)."""
    worst = max(abs(x) for x in np.asarray(K - K_given).ravel())
    return Condition("K is the given K", "P1", "scalar", scalar(-worst if worst else one))


def inner_condition(W: np.ndarray, h: Any, H: np.ndarray, I: np.ndarray, name: str) -> Condition:
    """I ⊆ E(W^-1, 1), i.e. h H^-1 ⪯ W, as [[W, h I], [h I, h H]] ⪰ 0 (Schur complement on
    h H > 0; no inverse formed)."""
    inner = np.block([[W, h * I.T], [h * I, h * H]])
    return Condition(name, "I ⊆ B", "semantic", sym(inner), strict=False)


def outer_condition(W: np.ndarray, s: Any, S: np.ndarray, name: str) -> Condition:
    """E(W^-1, 1) ⊆ S, i.e. W ⪯ s S^-1, as [[s W, W S], [S W, S]] ⪰ 0 (Schur complement on
    S > 0; no inverse formed)."""
    outer = np.block([[s * W, mm(W, S)], [mm(S, W), S]])
    return Condition(name, "B ⊆ S", "semantic", sym(outer), strict=False)


def vertex_containment_conditions(v: Values, Ws: list[np.ndarray], one: Any) -> list[Condition]:
    """I ⊆ E(W_i^-1, 1) ⊆ S per vertex for vertex barriers W_i (h H^-1 ⪯ W_i ⪯ s S^-1):
    :func:`inner_condition` and :func:`outer_condition` at each vertex.  ``one`` is 1 in the
    values' number type."""
    out = []
    for i, W in enumerate(Ws):
        tag = f"vertex {i + 1}"
        out += initial_conditions_W(v, W, f"I ⊆ B_i {tag}")
        out += safe_conditions_W(v, W, f"B_i ⊆ S {tag}")
    return out
