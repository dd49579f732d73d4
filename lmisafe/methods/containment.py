"""I ⊆ B ⊆ S in cvxpy, in the paper's formulation and in the exact (sigma-free) one.

Shared by Theorem 4 and Corollary 5 (and the saturated analysis), which differ only in the
invariance LMIs ((26)-(27) or (29)).  W = P^-1 throughout.

``paper`` — (22)-(25) as printed, sigma1 fixed (Remark 2), sigma2 and p variables:

* (22) p - sigma2 h > 0,           (23) sigma1 s - p > 0,
* (24) [[W, I], [I, sigma2 H]] > 0, (25) [[W, sigma1 W S], [sigma1 S W, sigma1 S]] > 0.

``exact`` — the same two containments without multipliers.  For centred ellipsoids the
S-procedure is lossless: E(H, h) ⊆ E(P, p) iff P/p ⪯ H/h, and E(P, p) ⊆ E(S, s) iff
P/p ⪰ S/s.  B = E(P, p) depends on P/p only, so take p = 1:

* I ⊆ B  ⇔  P ⪯ H/h  ⇔  [[W, I], [I, H/h]] ⪰ 0 (Schur complement on H/h ≻ 0): this is (24)
  with sigma2 = 1/h, and (22) (then 1 - 1 = 0) is dropped.  No inverse of H is formed, and
  with g = 1/h as a *variable* the LMI [[W, I], [I, g H]] ⪰ 0 is linear in (W, g): the
  largest certifiable h is one SDP, minimize g (objective ``max-h``).
* B ⊆ S  ⇔  P ⪰ S/s  ⇔  [[W, W S/s], [S W/s, S/s]] ⪰ 0 (Schur complement on S/s ≻ 0 gives
  W - W S W / s ⪰ 0, congruence with P gives P - S/s ⪰ 0): this is (25) with sigma1 = 1/s,
  and (23) is dropped.  Linear in W; no inverse of S is formed.

Both are imposed with the margin of every strict LMI (``M ⪰ margin I``), which keeps the
independent (non-strict, semantic) checks I ⊆ B, B ⊆ S conclusive in floating point.

References
----------
Lacerda & Silva, Theorem 4, eqs. (22)-(25); Remark 2 (sigma1 fixed).  S. Boyd et al.,
*Linear Matrix Inequalities in System and Control Theory*, SIAM 1994, sec. 2.6.3
(lossless S-procedure for two quadratic forms) and sec. 5.2.2 (ellipsoid containment).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ..formulation import Formulation
    from ..problem import Problem

__all__ = ["Containment", "add_containment", "round_down"]


def round_down(x: float, digits: int = 6) -> float:
    """``x > 0`` rounded *down* to ``digits`` significant digits (a level certified at x is
    certified at anything smaller, so the stored level is readable and still certified)."""
    if not x > 0:
        return x
    e = int(np.floor(np.log10(x))) - digits + 1
    scale = 10.0**e
    y = float(np.floor(x / scale) * scale)
    return y if y <= x else float(np.nextafter(y, 0.0))


class Containment:
    """The containment LMIs added to a formulation, and how to read their values back.

    Attributes
    ----------
    p : cvxpy expression or float
        The barrier level: a variable (paper) or 1.0 (exact).
    """

    def __init__(self, f: Formulation, problem: Problem, W: Any) -> None:
        import cvxpy as cp

        n = problem.n_x
        I = np.eye(n)
        self.exact = problem.design.formulation == "exact"
        self.max_h = problem.design.objective == "max-h"
        self.g: Any = None
        self.sigma2: Any = None
        if self.exact:
            self.p: Any = 1.0
            S_s = f.param("S_over_s", (n, n), symmetric=True)
            if self.max_h:
                self.g = f.var("g", nonneg=True)  # g = 1/h
                H = f.param("H", (n, n), symmetric=True)
                f.lmi("I ⊆ B (24, sigma2 = 1/h)", cp.bmat([[W, I], [I, self.g * H]]))
                self._data: dict[str, Any] = {"H": H, "S_over_s": S_s}
            else:
                H_h = f.param("H_over_h", (n, n), symmetric=True)
                f.lmi("I ⊆ B (24, sigma2 = 1/h)", cp.bmat([[W, I], [I, H_h]]))
                self._data = {"H_over_h": H_h, "S_over_s": S_s}
            f.lmi("B ⊆ S (25, sigma1 = 1/s)", cp.bmat([[W, W @ S_s], [S_s @ W, S_s]]))
        else:
            self.sigma2 = f.var("sigma2")
            self.p = f.var("p")
            h = f.param("h", nonneg=True)
            H = f.param("H", (n, n), symmetric=True)
            s1s = f.param("sigma1_s", nonneg=True)
            s1S = f.param("sigma1_S", (n, n), symmetric=True)
            f.scalar("(22) p - sigma2 h", self.p - self.sigma2 * h)
            f.scalar("(23) sigma1 s - p", s1s - self.p)
            f.lmi("(24)", cp.bmat([[W, I], [I, self.sigma2 * H]]))
            f.lmi("(25)", cp.bmat([[W, W @ s1S], [s1S @ W, s1S]]))
            self._data = {"h": h, "H": H, "sigma1_s": s1s, "sigma1_S": s1S}

    def set_data(self, pr: Problem) -> None:
        d = self._data
        if self.exact:
            d["S_over_s"].value = pr.S / pr.s
            if self.max_h:
                d["H"].value = pr.H
            else:
                d["H_over_h"].value = pr.H / pr.h
        else:
            d["h"].value = pr.h
            d["H"].value = pr.H
            d["sigma1_s"].value = pr.design.sigma1 * pr.s
            d["sigma1_S"].value = pr.design.sigma1 * pr.S

    def level(self) -> float:
        """p (the solver's value; 1.0 in the exact formulation)."""
        from ..formulation import scalar_value

        return 1.0 if self.exact else scalar_value(self.p)

    def multipliers(self, pr: Problem) -> dict[str, float]:
        """sigma1, sigma2 (paper); none in the exact formulation."""
        from ..formulation import scalar_value

        if self.exact:
            return {}
        return {"sigma1": pr.design.sigma1, "sigma2": scalar_value(self.sigma2)}

    def problem_changes(self) -> dict[str, float]:
        """For exact max-h: the certified level h = 1/g (rounded down), which becomes the
        certificate's ``problem.initial.h``; nothing otherwise."""
        from ..formulation import scalar_value

        if self.g is None:
            return {}
        return {"h": round_down(1.0 / scalar_value(self.g))}


def add_containment(f: Formulation, problem: Problem, W: Any) -> Containment:
    """Add I ⊆ B ⊆ S to ``f`` in the problem's formulation (see the module docstring)."""
    return Containment(f, problem, W)
