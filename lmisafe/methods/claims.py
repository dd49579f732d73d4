"""The clauses of a "certified" sentence, so that each method says only what holds for the
formulation and the problem at hand (a nominal system has no "every alpha"; a common
barrier also covers a time-varying alpha(t); a vertex-dependent one only constant alpha).

A method's ``certified`` (:class:`lmisafe.methods.Method`) is either a fixed sentence or a
function ``(formulation, vertices) -> sentence`` built from these clauses;
:meth:`lmisafe.methods.Method.certified_for` gives the sentence of a certificate.
"""

from __future__ import annotations

from typing import Any

__all__ = ["CONVERGES", "disturbance_scope", "over_alpha", "set_scope", "time_scope"]

#: Theorem 4's proof: (26) is strict, so with the sector condition (9) on B the derivative
#: of V = x'Px is negative on B minus the origin (compact): trajectories converge to 0.
CONVERGES = "and converges to the origin (V = x'Px strictly decreases on B except at 0)"


def over_alpha(vertices: int, common: bool, time: str = "t") -> str:
    """The uncertainty clause: nothing for one vertex (Remark 4: no uncertainty); "every
    alpha(t), constant or time-varying" for a barrier common to all vertices (the vertex
    conditions are affine in alpha at every instant); "every constant alpha" otherwise.
    ``time``: ``t`` (continuous) or ``k`` (discrete)."""
    if vertices <= 1:
        return "(a nominal system: one vertex, no uncertainty)"
    if common:
        return (
            f"and every alpha({time}) in the simplex, constant or time-varying (one barrier "
            "for every alpha)"
        )
    return (
        "and every CONSTANT alpha in the simplex (nothing is claimed for time-varying "
        f"alpha({time}))"
    )


def time_scope(kind: str, step: float | None) -> str:
    """What instants a certificate covers, appended to every claim of a discrete model
    (issue 26): the instants k only.  A model sampled from a continuous plant
    (``lmisafe discretize``, ``time.step = T``) is certified at t = kT and not between: the
    continuous state with the held input can leave S there (``time.kind: sampled`` certifies
    the trajectory between the samples too).  Nothing for continuous or sampled time, whose
    methods say it themselves."""
    if kind != "discrete":
        return ""
    if step is None:
        return " (at the instants k of the discrete model)"
    return (
        f" (at the sampling instants t = kT, T = {step:g}, only: the continuous trajectory "
        "between them is not covered)"
    )


def set_scope(initial: str | None, safe: list[str], safe_ellipsoid: bool) -> str:
    """What I and S are when the file writes boxes, vertices or half-spaces (issue 27),
    appended to a claim stated with E(H, h) and E(S, s): ``initial`` describes a polytope
    initial set (None: the ellipsoid), ``safe`` the safe set's polyhedral parts,
    ``safe_ellipsoid`` whether E(S, s) is part of it.  Empty when every set is an
    ellipsoid."""
    parts = []
    if initial is not None:
        parts.append(f"I = {initial} (not E(H, h))")
    if safe:
        pieces = (["E(S, s)"] if safe_ellipsoid else []) + safe
        parts.append("S = " + " ∩ ".join(pieces))
    return f" Here {'; '.join(parts)}." if parts else ""


def disturbance_scope(disturbance: Any, discrete: bool = False, performance: Any = None) -> str:
    """What a certificate of a problem with a ``disturbance`` (issue 29) covers, appended to
    its claim: the class and level of w (:meth:`lmisafe.model.disturbance.Disturbance.describe`)
    and how the claim changes: with energy, the loop is x' = A x + B sat(Kx) + E w and the
    trajectory stays in B = E(P, 1) (from I ⊆ E(P, 1 - kappa delta)); with amplitude, B is
    invariant.  Convergence to the origin is claimed only without disturbance (w = 0).
    Empty without a disturbance."""
    if disturbance is None:
        return ""
    if disturbance.kind == "energy":
        where = "V(x(t)) <= V(x(0)) + kappa delta and I ⊆ E(P, 1 - kappa delta)"
    elif discrete:
        where = "V(x+) < (1 - lambda) V(x) + nu w'w <= 1 on B, wbar^2 = lambda / nu"
    else:
        where = "V' < 0 on the boundary of B = E(P, 1) (S-procedure, wbar^2 = lambda / nu)"
    loop = "x+ = A x + B sat(Kx) + E w" if discrete else "x' = A x + B sat(Kx) + E w"
    gain = ""
    if performance is not None:
        total = "Σ_k z_k'z_k <= kappa Σ_k w_k'w_k" if discrete else "∫z'z <= kappa ∫w'w"
        gain = (
            f" For each such w, z = Cz x + Dz sat(Kx) has {total} + x(0)'Px(0): a regional "
            "L2 gain from w to z of at most gamma = sqrt(kappa) (the certificate's kappa)."
        )
    return (
        f" Under disturbance: for {disturbance.describe(discrete)} ({loop}), "
        f"every trajectory from I stays in B = E(P, 1) ⊆ S ∩ D_u ({where}); the convergence "
        "to the origin is for w = 0."
    ) + gain
