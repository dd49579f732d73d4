"""What a certificate means for the engineer: bounds over the barrier, in the problem's units.

Information computed in float from a certificate's numbers (no solver; the verdict is
:mod:`lmisafe.checking.verify`'s).  Every quantity is a support function of the barrier:

* the barrier is a list of ellipsoids E(P_k, p_k): one for a common P (Theorem 4,
  Corollary 5, ``pd-sector``), one per vertex for a vertex-dependent barrier (Theorem 3's
  P(α) = Σ α_i P_i, ``pd-dilated``'s W(α) = Σ α_i W_i), one per piece for a convex hull;
* max over B of |c x| is sqrt(p c P^-1 c') for one ellipsoid (:func:`lmisafe.model.sets.
  max_linear`); over every B(α) it is the largest value at the vertices (c P(α)^-1 c' is
  convex in α, c W(α) c' affine), and over a convex hull of ellipsoids the largest over the
  pieces: so the bounds below are exact (up to rounding) for every kind of barrier.

Reported: max |x_i| over B for each state; max |(K x)_j| over B against mu_0(j), and with it
whether saturation can be active inside B at all (if not, the loop is linear on B and the
saturation model did no work); the semi-axes with their directions; which containment is
active (I ⊆ B, B ⊆ S: the ratio max x'Mx/m over the inner set is 1 up to ``ACTIVE``); and,
for a common P when saturation cannot be active inside B, the guaranteed decay rate beta of
V = x'Px along every vertex's linear closed loop, V(x(t)) <= V(x(0)) e^(-beta t), beta the
smallest generalized eigenvalue of (-(A_i + B_i K)'P - P(A_i + B_i K), P) over the vertices
(V' is affine in α, so the vertices are enough); for a discrete-time problem the factor
rho = max over the vertices of the largest generalized eigenvalue of ((A_i + B_i K)'P(A_i +
B_i K), P), V(x(k+1)) <= rho V(x(k)) (x'(A+BK)'P(A+BK)x = |P^(1/2)(A+BK)x|^2 is convex in
alpha: the vertices are enough).

References
----------
Lacerda & Silva, sets (8), (10)-(12); Boyd et al., *Linear Matrix Inequalities in System and
Control Theory* (1994), §5.1 (decay rate).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lmisafe.model.sets import containment_ratio, max_linear, semi_axes

__all__ = ["ACTIVE", "Readout", "barrier_ellipsoids", "readout", "try_readout"]

#: A containment whose ratio is at least 1 - ACTIVE is reported as active (binding).
ACTIVE = 1e-4


def barrier_ellipsoids(
    cert: Mapping[str, Any],
) -> tuple[str, list[list[tuple[np.ndarray, float]]]]:
    """The barrier of a certificate as groups of ellipsoids E(P, p), one group per barrier
    set whose union over the groups is what the certificate covers: ``common`` ([[P]] for
    ``barrier.P``), ``vertex`` ([[P_i]] per vertex: ``barrier.P_vertices``, B(alpha) between
    them), ``hull`` ([[P_1..P_J]]: the convex hull of the pieces, ``barrier.P_pieces``) and
    ``hull-vertex`` (per vertex i the pieces P_ki: ``barrier.P_pieces`` of shape J x N)."""
    bar = cert["barrier"]
    p = float(bar.get("p", 1.0))

    def ell(M: Any) -> tuple[np.ndarray, float]:
        return np.asarray(M, dtype=float), p

    def inverse(W: Any) -> np.ndarray:  # the verified W; its inverse for the formulas
        Wm = np.asarray(W, dtype=float)
        return np.linalg.inv((Wm + np.swapaxes(Wm, -1, -2)) / 2)

    if "P" in bar:
        return "common", [[ell(bar["P"])]]
    # the verifier checks W_pieces / W_vertices (the P_ are informational copies): use W
    if "W_pieces" in bar or "P_pieces" in bar:
        pieces = inverse(bar["W_pieces"]) if "W_pieces" in bar else np.asarray(bar["P_pieces"])
        pieces = np.asarray(pieces, dtype=float)
        if pieces.ndim == 4:  # piece x vertex x n x n
            return "hull-vertex", [[ell(M) for M in pieces[:, i]] for i in range(pieces.shape[1])]
        return "hull", [[ell(M) for M in pieces]]
    if "W_vertices" in bar:
        return "vertex", [[ell(M)] for M in inverse(bar["W_vertices"])]
    if "P_vertices" in bar:
        return "vertex", [[ell(M)] for M in bar["P_vertices"]]
    raise KeyError("barrier.P, barrier.P_vertices or barrier.P_pieces")


@dataclass(frozen=True)
class Readout:
    """Bounds over the barrier in the problem's units (see the module docstring).

    ``states``: one mapping per state (name, unit, max_abs); ``inputs``: one per input (name,
    unit, max_abs_Kx, u_max, saturation_possible); ``axes``: the semi-axes (length and unit
    direction) of each barrier ellipsoid; ``containments``: I ⊆ B and B ⊆ S ratios and
    whether each is active; ``decay_rate`` (None when not given; for a discrete-time problem
    the contraction factor per step) and ``decay_note``.
    """

    kind: str
    states: list[dict[str, Any]]
    inputs: list[dict[str, Any]]
    axes: list[list[dict[str, Any]]]
    containments: list[dict[str, Any]]
    decay_rate: float | None
    decay_note: str
    #: ``1/s`` (continuous time: V(x(t)) <= V(x(0)) e^(-rate t)) or ``per step`` (discrete
    #: time: the contraction factor, V(x(k+1)) <= rate V(x(k))).
    decay_unit: str = "1/s"

    @property
    def saturation_possible(self) -> bool | None:
        """Whether some input can saturate inside B (None without saturation limits)."""
        flags = [i["saturation_possible"] for i in self.inputs]
        return None if any(f is None for f in flags) else any(flags)

    def to_dict(self) -> dict[str, Any]:
        return {
            "barrier": self.kind,
            "states": self.states,
            "inputs": self.inputs,
            "saturation_possible_in_B": self.saturation_possible,
            "axes": self.axes,
            "containments": self.containments,
            "decay_rate": self.decay_rate,
            "decay_unit": self.decay_unit,
            "decay_note": self.decay_note,
        }


def _signals(prob: Mapping[str, Any], key: str, prefix: str, n: int) -> list[dict[str, Any]]:
    given = prob.get(key) or []
    out = []
    for i in range(n):
        sig = given[i] if i < len(given) else {}
        if isinstance(sig, str):  # the short form: the name alone
            sig = {"name": sig}
        out.append({"name": sig.get("name", f"{prefix}{i + 1}"), "unit": sig.get("unit")})
    return out


def readout(cert: Mapping[str, Any]) -> Readout:
    """The engineering read-out of a (verified) certificate mapping."""
    prob = cert["problem"]
    kind, groups = barrier_ellipsoids(cert)
    ells = [e for group in groups for e in group]
    n = ells[0][0].shape[0]
    eye = np.eye(n)

    def sup(c: np.ndarray) -> float:  # max over B of |c x|, every kind of barrier
        return max(max_linear(c, P, p) for P, p in ells)

    from lmisafe.methods.loading import problem_from_dict

    pr = problem_from_dict(prob)  # the set kinds (lmisafe.model.polyhedra) as objects
    states: list[dict[str, Any]] = [{"name": sig.name, "unit": sig.unit} for sig in pr.states]
    if len(states) != n:
        states = _signals(prob, "states", "x", n)
    for i, st in enumerate(states):
        st["max_abs"] = sup(eye[i])
    K = np.atleast_2d(np.asarray(cert["controller"]["K"], dtype=float))
    u_max = (prob.get("saturation") or {}).get("u_max")
    inputs = _signals(prob, "inputs", "u", K.shape[0])
    for j, inp in enumerate(inputs):
        inp["max_abs_Kx"] = sup(K[j])
        mu = None if u_max is None else float(u_max[j])
        inp["u_max"] = mu
        inp["saturation_possible"] = None if mu is None else bool(inp["max_abs_Kx"] > mu)
    axes = []
    for P, p in ells:  # group by group
        lengths, dirs = semi_axes(P, p)
        axes.append(
            [
                {"length": float(a), "direction": _oriented(dirs[:, k])}
                for k, a in enumerate(lengths)
            ]
        )
    h = pr.h
    poly = pr.initial_polytope
    binding = ""

    n = pr.n_set  # a loop: the sets constrain the plant's states (lmisafe.model.loop)

    def section(P: np.ndarray) -> np.ndarray:  # B at xc = 0, where I lies
        return P[:n, :n]

    def projection(P: np.ndarray) -> np.ndarray:  # B's shadow on x, E(W_11^-1, p)
        return P if n == P.shape[0] else np.linalg.inv(np.linalg.inv(P)[:n, :n])

    def in_ratio(P: np.ndarray, p: float) -> float:
        nonlocal binding
        P = section(P)
        if poly is None:
            return containment_ratio(pr.H, h, P, p)
        vals = [h * float(v @ P @ v) / p for v in poly.points]
        j = int(np.argmax(vals))
        binding = f" (vertex {j + 1} of I: {[round(float(x), 6) for x in poly.points[j]]})"
        return vals[j]

    # I inside a hull: inside one piece is enough (a sufficient ratio); inside every B(alpha):
    # inside every vertex's; for vertex-dependent pieces, inside the first piece W_1(alpha) at
    # every vertex (h H^-1 <= W_1(alpha) is linear in alpha: then at every alpha)
    if kind == "hull-vertex":
        inner = max(in_ratio(*group[0]) for group in groups)
    else:
        inner = max(min(in_ratio(P, p) for P, p in group) for group in groups)
    rows = [("I ⊆ B", "max over I of x'Px/p" + binding, inner)]
    if pr.S_given:
        ratio = max(containment_ratio(projection(P), p, pr.S, pr.s) for P, p in ells)
        rows.append(("B ⊆ S", "max over B of x'Sx/s", ratio))
    if pr.safe_faces is not None:
        faces = pr.safe_faces
        for k, lab in enumerate(faces.labels()):
            ratio = max(max_linear(faces.F[k], projection(P), p) for P, p in ells)
            ratio /= float(faces.g[k])
            rows.append((f"B ⊆ S ({lab})", "max over B of f'x / g", ratio))
    contain = [
        {"check": name, "quantity": quantity, "ratio": ratio, "active": ratio >= 1 - ACTIVE}
        for name, quantity, ratio in rows
    ]
    rate, note = _decay(cert, kind, ells, inputs)
    discrete = (cert["problem"].get("time") or {}).get("kind") == "discrete"
    return Readout(
        kind, states, inputs, axes, contain, rate, note, "per step" if discrete else "1/s"
    )


def _oriented(v: np.ndarray) -> list[float]:
    """A unit direction with its largest entry positive (eigenvectors have no sign)."""
    k = int(np.argmax(np.abs(v)))
    return [float(x) for x in (v if v[k] >= 0 else -v)]


def _gen_min(M: np.ndarray, Li: np.ndarray) -> float:
    """The smallest generalized eigenvalue of (M, P), P = L L' (Li = L^-1)."""
    C = Li @ M @ Li.T
    return float(np.linalg.eigvalsh((C + C.T) / 2).min())


def _sector_rate(cert: Mapping[str, Any], P: np.ndarray, K: np.ndarray, Li: np.ndarray) -> float:
    """The decay rate the sector condition (26) itself certifies for the *saturated* loop
    inside B (common P, one G, T; Theorem 4's proof): with M_i the matrix of (26) at vertex
    i in P-coordinates (> 0) and psi the dead-zone, V' <= -[x; psi]'M(alpha)[x; psi]
    <= -x'(X - Y Z^-1 Y')x for M = [[X, Y], [Y', Z]], so V' <= -beta V with beta the
    smallest generalized eigenvalue of (X_i - Y_i Z_i^-1 Y_i', P) over the vertices
    (M(alpha) - beta diag(P, 0) >= 0 is affine in alpha: the vertices are enough).
    -inf when the certificate has no such multipliers."""
    from lmisafe.methods.conditions import sector_lmi

    mult = cert.get("multipliers") or {}
    if "G" not in mult or "T" not in mult:
        return -np.inf
    G = np.atleast_2d(np.asarray(mult["G"], dtype=float))
    T = np.atleast_2d(np.asarray(mult["T"], dtype=float))
    n = P.shape[0]
    beta = np.inf
    for A, B in certified_vertices(cert):
        M = np.asarray(sector_lmi(A, B, K, P, G, T), dtype=float)
        X, Y, Z = M[:n, :n], M[:n, n:], M[n:, n:]
        beta = min(beta, _gen_min(X - Y @ np.linalg.solve(Z, Y.T), Li))
    return beta


def certified_vertices(cert: Mapping[str, Any]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The vertices (A_i, B_i) of the system the certificate is about: the plant's, or for
    a loop (:mod:`lmisafe.model.loop`) the closed loop's in (x, xc), with a designed
    anti-windup gain inserted (``controller.E_aw``, which verify checks for that
    structure only)."""
    from lmisafe.methods.loading import problem_from_dict
    from lmisafe.model.loop import with_anti_windup

    pr = problem_from_dict(cert["problem"])
    pairs = list(zip(pr.A, pr.B, strict=True))
    if pr.structure == "anti-windup":
        E = np.asarray(cert["controller"]["E_aw"], dtype=float)
        K = np.atleast_2d(np.asarray(cert["controller"]["K"], dtype=float))
        pairs = [with_anti_windup(A, B, K, E) for A, B in pairs]
    return pairs


def _decay(
    cert: Mapping[str, Any],
    kind: str,
    ells: list[tuple[np.ndarray, float]],
    inputs: list[dict[str, Any]],
) -> tuple[float | None, str]:
    """The best decay the certificate's own V = x'Px gives inside B (module docstring):
    the largest beta with V' <= -beta V at every vertex (continuous time, in 1/s; for the
    saturated loop from (26)'s multipliers), or the smallest factor rho with
    V(x(k+1)) <= rho V(x(k)) (discrete time, per step)."""
    if kind == "vertex":
        return None, "not given: the barrier depends on alpha"
    if kind != "common":
        return None, "not given: the barrier is a convex hull, not one quadratic V"
    P = ells[0][0]
    K = np.atleast_2d(np.asarray(cert["controller"]["K"], dtype=float))
    L = np.linalg.cholesky((P + P.T) / 2)
    Li = np.linalg.inv(L)
    discrete = (cert["problem"].get("time") or {}).get("kind") == "discrete"
    saturating = any(i["saturation_possible"] for i in inputs)
    closed = [A + B @ K for A, B in certified_vertices(cert)]
    if discrete:
        if saturating:
            return None, "not given: saturation can be active inside B"
        rate = max(
            float(np.linalg.eigvalsh((C + C.T) / 2).max())
            for C in (Li @ (Acl.T @ P @ Acl) @ Li.T for Acl in closed)
        )
        if rate >= 1:
            return None, "not given: V = x'Px does not contract at every vertex"
        return rate, (
            "the contraction factor per step that the certificate proves: "
            "V(x(k+1)) <= factor V(x(k)) inside B, every alpha (float)"
        )
    slowest = max(float(np.linalg.eigvals(Acl).real.max()) for Acl in closed)
    beta = _sector_rate(cert, P, K, Li)
    how = "the sector condition (26)'s margins"
    if not saturating:
        lin = min(_gen_min(-(Acl.T @ P + P @ Acl), Li) for Acl in closed)
        if lin >= beta:
            beta, how = lin, "the linear closed loop at every vertex"
    if not beta > 0 or not np.isfinite(beta):
        why = "saturation can be active inside B and" if saturating else ""
        return None, f"not given: {why} V = x'Px is not shown to decrease at a rate"
    return beta, (
        f"a certified lower bound on the exponential decay rate of V = x'Px inside B, from "
        f"{how}: V(x(t)) <= V(x(0)) exp(-rate t), so |x| decays at least like "
        f"exp(-rate t / 2), every alpha (float); the barrier's rate, not the poles' (the "
        f"slowest vertex closed-loop eigenvalue has real part {slowest:.3g} 1/s)"
    )


def try_readout(cert: Mapping[str, Any]) -> Readout | None:
    """:func:`readout`, or None for a certificate without a gain or an ellipsoidal barrier
    (an infeasibility certificate)."""
    if "barrier" not in cert or "controller" not in cert:
        return None
    try:
        return readout(cert)
    except (KeyError, TypeError, ValueError, AttributeError, np.linalg.LinAlgError):
        return None  # an information display: never a reason to fail a command
