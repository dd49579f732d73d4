"""What is optimized (``design.objective``) and how certificates are compared.

========== =============================================================================
objective  meaning
========== =============================================================================
max-trace  OP2 (28): maximize trace W (W = P^-1)
max-logdet maximize log det W: the volume of E(W^-1, 1) (cvxpy ``log_det``)
max-h      the largest initial level h that can be certified.  Exact formulation: g = 1/h
           is a variable of a linear LMI, one SDP (minimize g).  Paper formulation: h
           multiplies the variable sigma2 in (22) (bilinear), but a point feasible at h is
           feasible at every h' < h, so feasibility is monotone in h and
           :func:`lmisafe.search.largest_h` bisects on h (each step a convex feasibility
           problem; a generalized-eigenvalue-type quasi-convex problem).
feasibility no objective
========== =============================================================================

Comparable numbers.  A certificate's barrier is the set B = E(P, p) = E(P/p, 1); the paper's
W = P^-1 alone is not comparable across formulations or sigma1 values (a smaller sigma1
inflates W and shrinks p; the paper's OP2 does not optimize p at all).  :func:`barrier_measures`
therefore measures B itself: trace and log det of (P/p)^-1 = p W, and vol(B) / vol(S).  For
the exact formulation (p = 1) they are its objectives exactly.

References
----------
Lacerda & Silva, Remark 3 and OP2 (28).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from lmisafe.model.sets import volume

__all__ = ["barrier_measures", "set_objective"]


def set_objective(f: Any, problem: Any, W: Any, g: Any = None) -> None:
    """Set ``f.objective`` (a :class:`~lmisafe.formulation.Formulation`) for the problem's
    objective; ``g`` is the exact formulation's 1/h variable (max-h), else None.

    Paper max-h builds a feasibility problem at the given h (the search varies h).
    """
    from lmisafe._cvxpy import import_cvxpy

    cp = import_cvxpy()

    obj = problem.design.objective
    if obj == "max-trace":
        f.objective = cp.Maximize(cp.trace(W))
    elif obj == "max-logdet":
        f.objective = cp.Maximize(cp.log_det(W))
    elif obj == "max-h" and g is not None:
        f.objective = cp.Minimize(g)


def barrier_measures(cert: Mapping[str, Any]) -> dict[str, float]:
    """Size of a certificate's barrier set B = E(P, p), comparable across formulations.

    Returns ``trace_W`` (trace P^-1, the paper's objective), ``trace_B`` = trace (P/p)^-1,
    ``logdet_B`` = log det (P/p)^-1, ``h`` (its initial level) and ``volume_ratio`` =
    vol(B) / vol(S).
    """
    P = np.asarray(cert["barrier"]["P"], dtype=float)
    p = float(cert["barrier"]["p"])
    W = np.linalg.inv(P)
    W = (W + W.T) / 2
    _sign, logdet = np.linalg.slogdet(p * W)
    pr = cert["problem"]
    S = np.asarray(pr["safe"]["S"], dtype=float)
    return {
        "trace_W": float(np.trace(W)),
        "trace_B": float(p * np.trace(W)),
        "logdet_B": float(logdet),
        "h": float(pr["initial"]["h"]),
        "volume_ratio": volume(P, p) / volume(S, float(pr["safe"]["s"])),
    }
