"""Hu & Lin's composite feedback: a nonlinear control law built from J pieces (issue 30).

Given the pieces W_k (B = co{E(W_k^-1, 1)}, :mod:`lmisafe.model.hull_sets`) and a gain F_k
per piece, the law is

    u = sat(F(gamma*(x)) x),  F(gamma) = Y(gamma) Q(gamma)^-1,
    Y(gamma) = sum_k gamma_k F_k W_k,  Q(gamma) = sum_k gamma_k W_k,

gamma*(x) a minimizer of x'Q(gamma)^-1 x on the simplex (the convex hull function's).  With
xi = Q(gamma*)^-1 x the unsaturated input is Y(gamma*) xi, so a controller needs, per sample,
gamma*(x) -- a smooth convex program in J unknowns -- and one n x n solve.  It is homogeneous
of degree one (u(t x) = t u(x) before saturation) and equals F_k x where only piece k is
active (gamma* = e_k).

:meth:`CompositeFeedback.evaluate` is the law as a controller implements it (an active-set
Newton method on the simplex, warm-started from the previous sample's gamma, V accurate to
~1e-9 relative: :func:`~lmisafe.model.hull_sets.hull_gauge`).
:meth:`CompositeFeedback.batch` evaluates it
at many states at once for the falsification search of :mod:`lmisafe.studies.bounds`: the
same active-set Newton method vectorized over the states, warm-started along the
trajectories with a few iterations per evaluation (its gap max_k xi'W_k xi - V >= 0 is
returned); the search only *looks* for a witness, which is then replayed with the
controller's law.

numpy and scipy only.

References
----------
T. Hu and Z. Lin, "Composite quadratic Lyapunov functions for constrained control systems",
IEEE TAC 48(3):440-450, 2003.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lmisafe.model.hull_sets import batch_gauge, hull_gauge

__all__ = ["CompositeFeedback"]

#: The batch's Newton iterations from a cold start and per warm evaluation, and its
#: optimality tolerance (relative gap; looser than the controller's: the search only looks).
COLD_ITERATIONS = 30
WARM_ITERATIONS = 6
BATCH_GAP_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class CompositeFeedback:
    """The law u = sat(F(gamma*(x)) x) of the pieces ``W`` and gains ``F`` (module
    docstring); calling it gives the *unsaturated* input F(gamma*(x)) x."""

    W: tuple[np.ndarray, ...]
    F: tuple[np.ndarray, ...]

    def __post_init__(self) -> None:
        if len(self.W) != len(self.F) or not self.W:
            raise ValueError("a composite feedback needs one gain per piece")

    @classmethod
    def of(cls, W: Sequence[Any], F: Sequence[Any]) -> CompositeFeedback:
        return cls(
            tuple(np.asarray(w, dtype=float) for w in W),
            tuple(np.asarray(f, dtype=float) for f in F),
        )

    @property
    def pieces(self) -> int:
        return len(self.W)

    @property
    def n_u(self) -> int:
        return int(self.F[0].shape[0])

    @property
    def rows(self) -> np.ndarray:
        """Every piece's gain rows stacked (J n_u x n_x): where saturation acts, per piece."""
        return np.vstack(self.F)

    def rate(self, A: np.ndarray, B: np.ndarray) -> float:
        """max_k ||A + B F_k||_2, the loop's fastest rate where one piece is active."""
        return max(float(np.linalg.norm(A + B @ F, 2)) for F in self.F)

    def evaluate(
        self, x: np.ndarray, start: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(F(gamma*(x)) x, gamma*(x)) at one state; ``start`` warm starts gamma*."""
        x = np.asarray(x, dtype=float)
        if not np.any(x):
            return np.zeros(self.n_u), np.eye(self.pieces)[0]
        _v, g = hull_gauge(x, self.W, start)
        Q = sum(gk * Wk for gk, Wk in zip(g, self.W, strict=True))
        xi = np.linalg.solve(Q, x)
        Y = sum(gk * (Fk @ Wk) for gk, Fk, Wk in zip(g, self.F, self.W, strict=True))
        return np.asarray(Y @ xi, dtype=float), g

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.evaluate(x)[0]

    def batch(
        self, X: np.ndarray, G: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(U, G, gap) at the rows of ``X``: the unsaturated inputs, the gammas (warm start:
        pass the previous ``G``; else a cold start from each row's best piece) and each
        row's relative gap (max_k xi'W_k xi - V) / V >= 0, by
        :func:`~lmisafe.model.hull_sets.batch_gauge`."""
        X = np.asarray(X, dtype=float)
        W = np.stack(self.W)
        norm = np.einsum("pi,pi->p", X, X) > 0
        Xs = np.where(norm[:, None], X, 1.0)  # the origin: any gamma (u = 0)
        its = COLD_ITERATIONS if G is None else WARM_ITERATIONS
        G, xi, gap = batch_gauge(W, Xs, G, its, BATCH_GAP_TOL)
        Y = np.stack([Fk @ Wk for Fk, Wk in zip(self.F, self.W, strict=True)])
        U = np.einsum("pk,kij,pj->pi", G, Y, xi) * norm[:, None]
        return U, G, gap

    def to_dict(self) -> dict[str, Any]:
        """The certificate's ``controller.F_pieces`` and ``barrier.W_pieces``."""
        return {"F_pieces": [F.tolist() for F in self.F], "W_pieces": [W.tolist() for W in self.W]}
