"""The semantic slacks of a certificate: what its sets mean, in float (information only).

Besides the verdicts, :func:`lmisafe.checking.verify.verify_certificate` reports these slacks
(the verdict is the matrix test): max over I of x'Px/p (I ⊆ B iff <= 1), max over B of x'Sx/s
(B ⊆ S iff <= 1), max over B of |(K-G)_(j) x| against mu_0(j) (B ⊆ D_u), and the largest decay
of x'Px along the unsaturated closed loop over the vertices.

numpy and the standard library only (no cvxpy, no scipy, no solver), like the verifier.

References
----------
Lacerda & Silva, Lemma 1 (8)-(9), sets (10)-(12).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["semantic_slacks"]


def _slack(check: str, quantity: str, value: float | None, rel: str, limit: float) -> dict:
    if value is not None and not math.isfinite(value):
        value = None  # JSON has no inf or nan
    holds = None
    if value is not None:
        holds = bool(value <= limit if rel == "<=" else value < limit)
    return {
        "check": check,
        "quantity": quantity,
        "value": value,
        "relation": rel,
        "limit": limit,
        "holds": holds,
    }


def semantic_slacks(v: Mapping[str, Any]) -> list[dict[str, Any]]:
    """What the certificate's sets mean, in float (information only; not the verdict).

    * ``I ⊆ B``: max over I = E(H, h) of x'Px/p (the largest generalized eigenvalue of
      (P/p, H/h)); contained iff <= 1.
    * ``B ⊆ S``: max over B = E(P, p) of x'Sx/s; contained iff <= 1.
    * ``B ⊆ D_u input j``: max over B of |(K-G)_(j) x| = sqrt(p c P^-1 c'), against mu_0(j).
    * ``closed-loop decrease``: max over the vertices and over x'Px = 1 of d/dt x'Px along
      x' = (A_i + B_i K) x, i.e. the largest eigenvalue of L^-1 (A_cl'P + P A_cl) L^-T with
      P = L L'; < 0 means x'Px decreases on the unsaturated closed loop at every vertex.
      For a discrete-time problem (``v["discrete"]``): x+ = (A_i + B_i K) x and
      A_cl'P A_cl - P in place of A_cl'P + P A_cl.

    A slack that cannot be computed (P not positive definite, p <= 0) is reported as None.
    """
    from lmisafe.model.sets import containment_ratio, max_linear

    P, p = v.get("P"), v.get("p")
    if not (isinstance(P, np.ndarray) and P.ndim == 2 and isinstance(p, float)):
        return []
    H, h, S, s = v["H"], v["h"], v["S"], v["s"]
    out: list[dict[str, Any]] = []

    def attempt(f: Any) -> float | None:
        if not p > 0:
            return None
        try:
            with np.errstate(all="ignore"):
                return float(f())
        except (np.linalg.LinAlgError, ValueError, ZeroDivisionError):
            return None

    points = v.get("I_points")
    if points is None:
        inner = attempt(lambda: containment_ratio(H, h, P, p))
    else:  # a polytope: its vertices (sqrt(h) v_j), the maximum of a convex function
        inner = attempt(lambda: max(h * float(x @ P @ x) for x in points) / p)
    out.append(_slack("I ⊆ B", "max over I of x'Px/p", inner, "<=", 1.0))
    if v.get("S_given", True):
        out.append(
            _slack(
                "B ⊆ S",
                "max over B of x'Sx/s",
                attempt(lambda: containment_ratio(P, p, S, s)),
                "<=",
                1.0,
            )
        )
    F, g = v.get("S_faces_F"), v.get("S_faces_g")
    if F is not None and g is not None:
        labels = v.get("S_faces_labels") or [f"face {k + 1}" for k in range(len(g))]
        for k, lab in enumerate(labels):
            out.append(
                _slack(
                    f"B ⊆ S ({lab})",
                    "max over B of f'x / g",
                    attempt(lambda k=k: max_linear(F[k], P, p) / g[k]),
                    "<=",
                    1.0,
                )
            )
    K, G, u = v.get("K"), v.get("G"), v.get("u_max")
    if isinstance(K, np.ndarray) and isinstance(G, np.ndarray) and u is not None:
        for j in range(K.shape[0]):
            c = (K - G)[j : j + 1, :]
            out.append(
                _slack(
                    f"B ⊆ D_u input {j + 1}",
                    f"max over B of |(K-G)_({j + 1}) x|",
                    attempt(lambda c=c: max_linear(c, P, p)),
                    "<=",
                    float(u[j]),
                )
            )
    if isinstance(K, np.ndarray):

        def decrease() -> float:
            Li = np.linalg.inv(np.linalg.cholesky(P))
            worst = -math.inf
            for A, B in zip(v["A"], v["B"], strict=True):
                Acl = A + B @ K
                D = Acl.T @ P @ Acl - P if discrete else Acl.T @ P + P @ Acl
                C = Li @ D @ Li.T
                worst = max(worst, float(np.linalg.eigvalsh((C + C.T) / 2).max()))
            return worst

        discrete = bool(v.get("discrete"))
        out.append(
            _slack(
                "closed-loop decrease",
                "max over vertices, x'Px = 1 of "
                + ("V(x+) - V(x)" if discrete else "d/dt x'Px")
                + " (u = Kx)",
                attempt(decrease),
                "<",
                0.0,
            )
        )
    return out
