"""The loop: plant, what is measured, the controller and anti-windup, as one polytopic system.

A problem file may say what the plant measures (``output: {C}``), give a dynamic controller
(``controller.dynamic: {Ac, Bc, Cc, Dc}``) and an anti-windup gain (``anti_windup: {Ec}``,
given or ``design``).  The loop is assembled here, once, into the saturated polytopic system
every method is stated on, so that no method knows a controller structure:

Plant (vertex i) and controller, with u = Cc xc + Dc y the controller's output, sat(u) the
plant's input and the anti-windup term Ec (sat(u) - u)::

    x'  = A_i x + B_i sat(u),                y = C x,
    xc' = Ac xc + Bc y + Ec (sat(u) - u),    u = Cc xc + Dc y.

In zeta = (x, xc) this is zeta' = A~_i zeta + B~_i sat(K~ zeta), the model (7) of the paper with
a given gain (problem P1):

    K~   = [Dc C, Cc],
    A~_i = [[A_i, 0], [Bc C, Ac]] - [0; Ec] K~,     B~_i = [B_i; Ec].

(From xc' = Ac xc + Bc C x + Ec sat(u) - Ec K~ zeta.)  Because A~_i + B~_i K~ = [[A_i + B_i Dc C,
B_i Cc], [Bc C, Ac]] does not depend on Ec, the dead-zone form zeta' = (A~_i + B~_i K~) zeta -
B~_i psi(K~ zeta), psi(u) = u - sat(u), has Ec only in the term B~_i = [B_i; 0] + [0; I] Ec:
the anti-windup design is linear in X = Ec Y (Gomes da Silva & Tarbouriech, IEEE TAC 50(1),
2005), see :mod:`lmisafe.methods.anti_windup`.

The sets of the file live on the plant's states: I ⊆ R^{n_x} with the controller starting at
rest, xc(0) = 0, and S on x only.  In zeta: I~ = I x {0} (a degenerate set) and S~ = S x
R^{n_c} (a cylinder); :attr:`Problem.n_set` says how many leading coordinates of zeta the
sets constrain, and the containments (:mod:`lmisafe.methods.containment`,
:mod:`lmisafe.methods.conditions`) state them on the section and the projection of the
barrier:

* I x {0} ⊆ E(P, p) iff I ⊆ E(P_11, p) (the section at xc = 0; in W = P^-1:
  W - h E'H^-1 E ⪰ 0 with E = [I 0], by the Schur complement of the (2, 2) block);
* E(P, p) ⊆ S x R^{n_c} iff the projection of E(P, p) on x, E((P/P_22), p) with
  W_11 = (P/P_22)^-1, lies in S: W_11 ⪯ s S^-1, i.e. s P - p E'S E ⪰ 0; a face f'x <= g
  of S is the face (f, 0)'zeta <= g of the cylinder.

A static output feedback u = sat(K y) is the loop with no controller state: K~ = K C.

References
----------
S. Tarbouriech, G. Garcia, J. M. Gomes da Silva Jr. and I. Queinnec, *Stability and
Stabilization of Linear Systems with Saturating Actuators*, Springer 2011, ch. 3 (the
closed loop with a dynamic controller and anti-windup, eqs. (3.2)-(3.6)) and ch. 7
(anti-windup).  J. M. Gomes da Silva Jr. and S. Tarbouriech, "Antiwindup design with
guaranteed regions of stability: an LMI-based approach", IEEE TAC 50(1), 2005.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

__all__ = ["DynamicController", "Loop", "assemble", "output_state_gain", "with_anti_windup"]


def assemble(
    As: Any,
    Bs: Any,
    C: Any,
    Ac: Any,
    Bc: Any,
    Cc: Any,
    Dc: Any,
    Ec: Any = None,
    mul: Any = np.matmul,
) -> tuple[list[Any], list[Any], Any]:
    """(A~_i, B~_i, K~) of the module docstring: the loop of the plant vertices (A_i, B_i),
    y = C x, and the controller (Ac, Bc, Cc, Dc) with the anti-windup gain Ec (None: none),
    in float (``mul`` = ``np.matmul``) or exact / bounded arithmetic (``mul`` =
    :func:`lmisafe.linalg.matmul`, object arrays)."""
    Ac = np.asarray(Ac)
    nc = Ac.shape[0]
    exact = Ac.dtype == object
    zero = 0 * Ac.ravel()[0] if exact else 0.0
    dtype: Any = object if exact else float
    K = np.hstack([mul(np.asarray(Dc), np.asarray(C)), np.asarray(Cc)])
    BcC = mul(np.asarray(Bc), np.asarray(C))
    out_A, out_B = [], []
    for A, B in zip(As, Bs, strict=True):
        A, B = np.asarray(A), np.asarray(B)
        n, nu = A.shape[0], B.shape[1]
        At = np.block([[A, np.full((n, nc), zero, dtype=dtype)], [BcC, Ac]])
        Bt = np.vstack([B, np.full((nc, nu), zero, dtype=dtype)])
        if Ec is not None:
            E = np.vstack([np.full((n, nu), zero, dtype=dtype), np.asarray(Ec)])
            At, Bt = with_anti_windup(At, Bt, K, E, mul)
        out_A.append(At)
        out_B.append(Bt)
    return out_A, out_B, K


def output_state_gain(K_output: np.ndarray, C: np.ndarray) -> np.ndarray:
    """The state gain K C of a static output gain u = K y, y = C x: each entry the float
    nearest to the exact rational product (exactly K C whenever that is a float, e.g. a C of
    zeros and ones).  What a certificate stores as ``controller.K`` beside ``K_output``; the
    check recomputes it (:mod:`lmisafe.methods.static_output`)."""
    from fractions import Fraction

    Kq = [[Fraction(float(x)) for x in row] for row in np.asarray(K_output, dtype=float)]
    Cq = [[Fraction(float(x)) for x in row] for row in np.asarray(C, dtype=float)]
    ny, n = len(Cq), len(Cq[0]) if Cq else 0
    return np.array(
        [
            [float(sum((row[k] * Cq[k][j] for k in range(ny)), Fraction(0))) for j in range(n)]
            for row in Kq
        ],
        dtype=float,
    ).reshape(len(Kq), n)


def with_anti_windup(
    A: np.ndarray, B: np.ndarray, K: np.ndarray, E: np.ndarray, mul: Any = np.matmul
) -> tuple[np.ndarray, np.ndarray]:
    """(A~ - E K~, B~ + E): a vertex of the loop without anti-windup with the anti-windup
    term E = [0; Ec] inserted (module docstring); ``mul`` is the product to use (exact or
    bounded arithmetic in verify)."""
    return A - mul(E, K), B + E


@dataclass(frozen=True, eq=False)
class DynamicController:
    """xc' = Ac xc + Bc y, u = Cc xc + Dc y (n_c states, n_y inputs y, n_u outputs u)."""

    Ac: np.ndarray
    Bc: np.ndarray
    Cc: np.ndarray
    Dc: np.ndarray

    @property
    def n_c(self) -> int:
        return int(self.Ac.shape[0])

    def to_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k).tolist() for k in ("Ac", "Bc", "Cc", "Dc")}


@dataclass(frozen=True, eq=False)
class Loop:
    """The plant's vertices, its output matrix and the controller, before assembly.

    Attributes
    ----------
    A, B : tuple of ndarray
        The plant's vertices A_i (n_x x n_x), B_i (n_x x n_u).
    C : ndarray
        y = C x (n_y x n_x); the identity when the file has no ``output``.
    dynamic : DynamicController or None
        A given dynamic controller; None for a static gain u = sat(K y).
    K_output : ndarray or None
        A given static output gain K (n_u x n_y), u = sat(K y); None when designed or when
        the controller is dynamic.
    Ec : ndarray or None
        A given anti-windup gain (n_c x n_u); None when absent or designed.
    Ec_design : bool
        ``anti_windup: {Ec: design}``: the gain is the method's variable.
    output_given : bool
        The file has an ``output`` section (written back by :meth:`to_dict`).
    """

    A: tuple[np.ndarray, ...]
    B: tuple[np.ndarray, ...]
    C: np.ndarray
    dynamic: DynamicController | None = None
    K_output: np.ndarray | None = None
    Ec: np.ndarray | None = None
    Ec_design: bool = False
    output_given: bool = True

    @property
    def n_x(self) -> int:
        """The plant's states (the sets' dimension)."""
        return int(self.A[0].shape[0])

    @property
    def n_c(self) -> int:
        """The controller's states (0 for a static gain)."""
        return 0 if self.dynamic is None else self.dynamic.n_c

    @property
    def n_y(self) -> int:
        return int(self.C.shape[0])

    @property
    def anti_windup(self) -> bool:
        return self.Ec is not None or self.Ec_design

    def gain(self) -> np.ndarray | None:
        """K~ = [Dc C, Cc] (dynamic), K C (a given static output gain), else None."""
        if self.dynamic is not None:
            d = self.dynamic
            return np.hstack([d.Dc @ self.C, d.Cc])
        if self.K_output is not None:
            return self.K_output @ self.C
        return None

    def aw_input(self) -> np.ndarray:
        """R = [0; I] (n_x + n_c) x n_c: where the anti-windup term enters zeta'."""
        return np.vstack([np.zeros((self.n_x, self.n_c)), np.eye(self.n_c)])

    def vertices(self, Ec: np.ndarray | None = None) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """(A~_i, B~_i) of the module docstring, with the anti-windup gain ``Ec`` (default
        the given one, or none)."""
        if self.dynamic is None:
            return list(self.A), list(self.B)
        d = self.dynamic
        E = self.Ec if Ec is None else Ec
        As, Bs, _K = assemble(self.A, self.B, self.C, d.Ac, d.Bc, d.Cc, d.Dc, E)
        return As, Bs

    def with_Ec(self, Ec: np.ndarray) -> Loop:
        """The loop with the anti-windup gain given."""
        return replace(self, Ec=np.asarray(Ec, dtype=float), Ec_design=False)

    def to_dict(self) -> dict[str, Any]:
        """The ``output``, ``controller`` and ``anti_windup`` sections of the file."""
        out: dict[str, Any] = {}
        if self.output_given:
            out["output"] = {"C": self.C.tolist()}
        if self.dynamic is not None:
            out["controller"] = {"dynamic": self.dynamic.to_dict()}
        elif self.K_output is not None:
            out["controller"] = {"K": self.K_output.tolist()}
        if self.Ec_design:
            out["anti_windup"] = {"Ec": "design"}
        elif self.Ec is not None:
            out["anti_windup"] = {"Ec": self.Ec.tolist()}
        return out
