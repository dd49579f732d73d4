"""Controller structures of the common-W programs: the barrier W and R = K W, built once.

Theorem 4 and its discrete-time form (:func:`lmisafe.methods.theorem4.common_w_formulate`)
are stated on W = P^-1 and R = K W, where K is the state gain of u = sat(K x).  What the
controller may be changes only these two expressions; every LMI ((26) or (dt-26), (27), the
containments) is then written once, on (W, R).  :func:`common_w` asks the problem:

* ``state``, K designed: W = W' and R free, K = R W^-1 (the paper's Theorem 4).
* K given (``theorem4-analysis``, a given static output gain analysed as K C, a dynamic
  controller's K~ = [Dc C, Cc]): W free, R = K W with K data.
* ``output``, u = sat(K y), y = C x, K designed (``static-output``, ``dt-static-output``):
  the state gain is K C, so R = K C W must be linear in the variables.  If C W = M C for
  some M, then R = K M C = L C with L = K M, and K = L M^-1.  The structure C W = M C is
  imposed without an equality constraint by the parametrization below.

The dilated programs (``pd-dilated``, ``static-output-dilated``) state the gain on a common
slack G (not symmetric) instead: K = L G^-1 with L = K G.  For u = sat(K y) the state gain is
K C, so L = K C G, which the same structure C G = M C makes linear: L = K M C = L_y C,
K = L_y M^-1 (:func:`dilated_slack`; below).

Output structure: C W = M C without an equality
------------------------------------------------
Let C (n_y x n_x) have full row rank (the loader checks it), N (n_x x (n_x - n_y)) an
orthonormal basis of null(C) and Q = [C; N'] (invertible: the rows of C span null(C)^⊥,
those of N' span null(C)).  Then

    W = Q^-1 blkdiag(W1, W2) Q^-T,   W1 = W1' (n_y x n_y),  W2 = W2' ((n_x - n_y) square),

is linear in (W1, W2), and

*(⇒) every such W satisfies C W = M C with M = W1 (C C')^-1.*  From Q Q^-1 = I,
C Q^-1 = [I 0], so C W = [W1 0] Q^-T.  And M C = M [I 0] Q = M [I 0] (Q Q') Q^-T with
Q Q' = blkdiag(C C', I) (C N = 0, N'N = I), so M C = [M C C', 0] Q^-T = [W1 0] Q^-T.
W > 0 iff W1 > 0 and W2 > 0 (a congruence), and then M is invertible.

*(⇐) every W > 0 with C W = M C is of this form.*  X = Q W Q' > 0 has the off-diagonal
block C W N = M C N = 0, so X = blkdiag(W1, W2) with W1 = C W C', W2 = N'W N, and
W = Q^-1 X Q^-T.  (M = C W C' (C C')^-1 is then forced.)

So the parametrization loses nothing against the structure C W = M C.  The output gain is
K = L M^-1 = L (C C') W1^-1 and the state gain K C satisfies K C W = L M^-1 M C = L C = R:
the LMIs hold for u = sat(K C x) exactly as Theorem 4's for a given gain, which is how the
certificate is checked.  The structure is a sufficient condition (a W with C W = M C is a
restriction of Theorem 4's W); on Example 2 with y = x1 no common W exists at all (issue 28),
and the program's infeasibility certificate proves it for this structure.

*The slack G of the dilated LMIs* need not be symmetric.  Then X = Q G Q' =
[[C G C', C G N], [N'G C', N'G N]] has C G N = M C N = 0 but a free N'G C', so the
G with C G = M C are exactly G = Q^-1 [[G1, 0], [G3, G2]] Q^-T with G1, G2, G3 free
(block lower triangular; the same two lines prove both directions, with C G = [G1 0] Q^-T).
G1 = C G C' is nonsingular because the dilated LMI imposes G + G' > 0 (so
G1 + G1' = C (G + G') C' > 0), and K = L_y M^-1 = L_y (C C') G1^-1.

*The sector multiplier needs no structure.*  In Lemma 1 (9) the matrix G (Z = G W) is a free
multiplier of the proof: it is not implemented by the controller, which applies only K y.
The region D_u(G) of (8) and the sector condition are statements about x for any G, so
Z stays a free n_u x n_x matrix; structuring it (e.g. G = G_y C) would only shrink the
feasible set.

In balanced coordinates (x = T x~, :mod:`lmisafe.methods.scaling`) the output is
y = C T x~: the program uses C~ = C T (``Problem.output_C``), y keeps its units, and the
output gain maps like an input row only (``K_output`` has index kinds (u, y)).

References
----------
Lacerda & Silva, Theorem 4, Lemma 1.  C. A. R. Crusius and A. Trofino, "Sufficient LMI
conditions for output feedback control problems", IEEE TAC 44(5):1053-1057, 1999 (the
structure C W = M C, K = L M^-1).  Tarbouriech, Garcia, Gomes da Silva & Queinnec,
*Stability and Stabilization of Linear Systems with Saturating Actuators*, Springer 2011,
ch. 3.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation
    from lmisafe.model.problem import Problem

__all__ = ["CommonW", "DilatedSlack", "common_w", "dilated_slack", "output_basis"]


@dataclass
class CommonW:
    """W and R = K W of a common-W program for the problem's controller structure.

    ``set_data(problem)`` loads the data Parameters (a given K); ``controller(W, R, problem)``
    -> the certificate's ``controller`` section (K, and K_output for an output gain) from
    the values of W and R (balanced coordinates, like every extracted number)."""

    W: Any
    R: Any
    set_data: Callable[[Problem], None]
    controller: Callable[[np.ndarray, np.ndarray, Problem], dict[str, np.ndarray]]


def output_basis(C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Q^-1, C C') with Q = [C; N'], N an orthonormal basis of null(C) (module docstring)."""
    import scipy.linalg

    N = scipy.linalg.null_space(C)
    Q = np.vstack([C, N.T])
    return np.linalg.inv(Q), C @ C.T


def common_w(f: Formulation, problem: Problem, *, given: bool) -> CommonW:
    """The (W, R) of the problem's structure (module docstring); ``given``: the method takes
    K from the problem (R = K W)."""
    import cvxpy as cp

    n, nu = problem.n_x, problem.n_u
    if given:
        W = f.var("W", (n, n), symmetric=True)
        Ks = f.param("K", (nu, n))

        def set_given(pr: Problem) -> None:
            assert pr.K is not None
            Ks.value = pr.K

        def given_gain(Wv: np.ndarray, Rv: np.ndarray, pr: Problem) -> dict[str, np.ndarray]:
            assert pr.K is not None
            return {"K": np.array(pr.K, dtype=float)}

        return CommonW(W, Ks @ W, set_given, given_gain)
    if problem.output_C is not None:
        C = np.asarray(problem.output_C, dtype=float)
        ny = C.shape[0]
        Qi, CC = output_basis(C)
        W1 = f.var("W1", (ny, ny), symmetric=True)
        if ny < n:
            W2 = f.var("W2", (n - ny, n - ny), symmetric=True)
            X = cp.bmat([[W1, np.zeros((ny, n - ny))], [np.zeros((n - ny, ny)), W2]])
        else:
            X = W1
        L = f.var("L", (nu, ny))

        def output_gain(Wv: np.ndarray, Rv: np.ndarray, pr: Problem) -> dict[str, np.ndarray]:
            W1v = C @ Wv @ C.T  # = W1 (module docstring, the converse)
            W1v = (W1v + W1v.T) / 2
            Lv = np.asarray(L.value, dtype=float).reshape(nu, ny)
            K_out = np.linalg.solve(W1v, (Lv @ CC).T).T  # L (C C') W1^-1 (W1 = W1')
            return {"K": K_out @ C, "K_output": K_out}

        return CommonW(Qi @ X @ Qi.T, L @ C, lambda pr: None, output_gain)
    W = f.var("W", (n, n), symmetric=True)
    R = f.var("R", (nu, n))

    def state_gain(Wv: np.ndarray, Rv: np.ndarray, pr: Problem) -> dict[str, np.ndarray]:
        return {"K": np.linalg.solve(Wv, Rv.T).T}

    return CommonW(W, R, lambda pr: None, state_gain)


@dataclass
class DilatedSlack:
    """The slack G and L = K G of a dilated program (``gain(G, L)`` -> the ``controller``
    section, K and K_output for an output gain; balanced coordinates)."""

    G: Any
    L: Any
    controller: Callable[[np.ndarray, np.ndarray], dict[str, np.ndarray]]


def dilated_slack(f: Formulation, problem: Problem) -> DilatedSlack:
    """G and L = K G for the problem's structure: free (state feedback, K = L G^-1), or for a
    designed output gain G = Q^-1 [[G1, 0], [G3, G2]] Q^-T and L = L_y C (module docstring)."""
    import cvxpy as cp

    n, nu = problem.n_x, problem.n_u
    if problem.output_C is None:
        G = f.var("G", (n, n))
        L = f.var("L", (nu, n))

        def state_gain(Gv: np.ndarray, Lv: np.ndarray) -> dict[str, np.ndarray]:
            return {"K": np.linalg.solve(Gv.T, Lv.T).T}  # K = L G^-1

        return DilatedSlack(G, L, state_gain)
    C = np.asarray(problem.output_C, dtype=float)
    ny = C.shape[0]
    Qi, CC = output_basis(C)
    G1 = f.var("G1", (ny, ny))
    if ny < n:
        G2 = f.var("G2", (n - ny, n - ny))
        G3 = f.var("G3", (n - ny, ny))
        X = cp.bmat([[G1, np.zeros((ny, n - ny))], [G3, G2]])
    else:
        X = G1
    Ly = f.var("L_y", (nu, ny))

    def output_gain(Gv: np.ndarray, Lv: np.ndarray) -> dict[str, np.ndarray]:
        G1v = C @ Gv @ C.T  # = G1
        Lyv = np.asarray(Ly.value, dtype=float).reshape(nu, ny)
        K_out = np.linalg.solve(G1v.T, (Lyv @ CC).T).T  # L_y (C C') G1^-1
        return {"K": K_out @ C, "K_output": K_out}

    return DilatedSlack(Qi @ X @ Qi.T, Ly @ C, output_gain)
