"""What is optimized (``design.objective``) and how certificates are compared.

=============== =====================================================================
objective       meaning
=============== =====================================================================
max-trace       OP2 (28): maximize trace W (W = P^-1)
max-logdet      maximize log det W: the volume of E(W^-1, 1) (cvxpy ``log_det``)
max-h           the largest initial level h that can be certified.  Exact formulation: h is a
                variable of the linear LMI W - h H^-1 ⪰ 0 (I ⊆ B), one SDP (maximize h; see
                :mod:`lmisafe.methods.containment`).  Paper formulation: h
                multiplies the variable sigma2 in (22) (bilinear); feasibility is monotone in h
                (the method's ``monotone`` in the registry), so
                :func:`lmisafe.studies.search.largest_h` bisects on h
                (:mod:`lmisafe.studies.bisection`; each step a convex feasibility problem).
max-disturbance the largest disturbance level (energy delta or amplitude wbar) for the given
                I and S (:mod:`lmisafe.methods.disturbance`): at the fixed scalar (rho, lambda)
                one SDP (minimize kappa or nu); :mod:`lmisafe.studies.disturbance` searches the
                scalar, and the certified level is written back into ``problem.disturbance``
min-l2-gain     the smallest gamma = sqrt(kappa) with int z'z <= gamma^2 int w'w + x(0)'Px(0)
                at the given energy delta (``performance: {Cz, Dz}``; minimize kappa)
feasibility     no objective
=============== =====================================================================

Comparable numbers.  A certificate's barrier is the set B = E(P, p) = E(P/p, 1); the paper's
W = P^-1 alone is not comparable across formulations or sigma1 values (a smaller sigma1
inflates W and shrinks p; the paper's OP2 does not optimize p at all).
:meth:`lmisafe.checking.certificate.Certificate.barrier_measures` therefore measures B
itself: trace and log det of (P/p)^-1 = p W, and vol(B) / vol(S).  For
the exact formulation (p = 1) they are its objectives exactly.

References
----------
Lacerda & Silva, Remark 3 and OP2 (28).
"""

from __future__ import annotations

from typing import Any

__all__ = ["FORMULATION_WORDS", "OBJECTIVE_WORDS", "in_words", "set_objective"]

#: ``design.objective`` in words, the paper's name and equation in brackets (issue 31).
OBJECTIVE_WORDS = {
    "max-trace": "maximize trace W (OP2, (28))",
    "max-logdet": "maximize log det W (the volume of B)",
    "max-h": "maximize the initial level h",
    "feasibility": "any certificate (feasibility)",
}
#: ``design.formulation`` in words.
FORMULATION_WORDS = {
    "paper": "the paper's LMIs as printed ((22)-(25) with sigma1 fixed, p < 1)",
    "exact": "exact containments (I ⊆ B ⊆ S lossless in place of (22)-(25), p = 1)",
}


def in_words(objective: str, formulation: str | None = None) -> str:
    """``objective`` (and ``formulation``) in words, for titles: "the largest certified
    initial level h, exact containments (...)"."""
    out = OBJECTIVE_WORDS.get(objective, objective)
    if formulation:
        out += ", " + FORMULATION_WORDS.get(formulation, f"formulation {formulation}")
    return out


def set_objective(f: Any, problem: Any, W: Any, h: Any = None, disturbance: Any = None) -> None:
    """Set ``f.objective`` (a :class:`~lmisafe.methods.formulation.Formulation`) for the
    problem's objective; ``h`` is the exact formulation's variable initial level (max-h,
    :attr:`lmisafe.methods.containment.Containment.h_var`), else None.

    Paper max-h builds a feasibility problem at the given h (the search varies h).
    """
    import cvxpy as cp

    obj = problem.design.objective
    n = problem.n_set
    if n < W.shape[0]:  # a loop: the projection of B on the plant's states, E(W_11^-1, 1),
        W = W[:n, :n]  # whose size does not depend on the controller's coordinates
    if obj == "max-trace":
        f.objective = cp.Maximize(cp.trace(W))
    elif obj == "max-logdet":
        f.objective = cp.Maximize(cp.log_det(W))
    elif obj == "max-h" and h is not None:
        f.objective = cp.Maximize(h)
    elif obj in ("max-disturbance", "min-l2-gain") and disturbance is not None:
        f.objective = disturbance.objective
