"""An LMI's linear part as congruence terms ``L X M'``, read off its cvxpy expression:
:func:`expression_terms`.

Every PSD constraint lmisafe builds is an affine expression in a few matrix variables made
of constants times variables, transposes, sums, block matrices, slices and ``diag(y)``.
Walking that expression tree gives its linear part as congruence terms: a variable is
``I X I'``; ``C @ E`` multiplies every L by C and ``E @ C`` every M by C'; a transpose swaps
L and M and transposes the index map; ``bmat`` pads L (block row) and M (block column) with
zeros; a slice selects rows of L and M; a scalar times a constant matrix C = sum_r sigma_r
u_r v_r' becomes one term per singular value.  Any other node (or a constant with no
value) raises :class:`Unsupported`.

Which coordinate each entry of a variable is, is the caller's: ``maps`` gives, per
variable id, an integer array of its entries' coordinates (-1 for none).  The solver's
structured Schur complement uses the compiled program's columns
(:mod:`lmisafe.solving.structure`), the affine operator of :mod:`lmisafe.methods.operator`
the method's own coordinates.  A term is a reading, never trusted: both compare it with the
expression's own values before using it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "Occurrences",
    "Term",
    "Unsupported",
    "expression_terms",
    "occurrences",
    "terms_matrix",
]

#: One congruence term (L, e, M): the matrix L X M' with X[i, j] = x[e[i, j]] (0 where e < 0);
#: L is k x a, e is a x b (integers), M is k x b.
Term = tuple[np.ndarray, np.ndarray, np.ndarray]


class Unsupported(Exception):
    """A node the walk does not turn into congruence terms."""


def _x_of(e: np.ndarray, x: np.ndarray) -> np.ndarray:
    X = np.zeros(e.shape)
    on = e >= 0
    X[on] = x[e[on]]
    return X


def terms_matrix(terms: Sequence[Term], x: np.ndarray) -> np.ndarray:
    """sum_s L_s X_s(x) M_s' (the linear part of the LMI at x)."""
    out = np.zeros((terms[0][0].shape[0], terms[0][2].shape[0]))
    for L, e, M in terms:
        out += L @ _x_of(e, x) @ M.T
    return out


#: The entries of an index map holding each coordinate: (u, [(rows, I, J), ...]) -- u the
#: distinct coordinates (sorted); the r-th triple lists, for the coordinates u[rows] that
#: have an r-th entry, that entry (I, J) (rows = all for r = 0).
Occurrences = tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray, np.ndarray]]]


def occurrences(e: np.ndarray) -> Occurrences:
    """For an index map e: its distinct coordinates and the entries (i, j) holding each
    (:data:`Occurrences`; a symmetric variable's off-diagonal coordinate has two)."""
    i, j = np.nonzero(e >= 0)
    x = e[i, j]
    order = np.argsort(x, kind="stable")
    i, j, x = i[order], j[order], x[order]
    u, first, counts = np.unique(x, return_index=True, return_counts=True)
    rank = np.arange(x.size) - np.repeat(first, counts)
    row = np.repeat(np.arange(u.size), counts)
    out = []
    for r in range(int(counts.max()) if counts.size else 0):
        at = rank == r
        out.append((row[at], i[at], j[at]))
    return u, out


def expression_terms(e: Any, maps: dict[int, np.ndarray]) -> list[Term]:
    """The linear part of the 2-D (or scalar) cvxpy expression ``e`` as congruence terms
    (module docstring), terms with the same index map and M (or L) merged; raises
    :class:`Unsupported` (also for any inconsistency the walk runs into, so that a caller
    falls back to reading the data instead of failing)."""
    try:
        terms = _terms(e, maps)
    except Unsupported:
        raise
    except Exception as exc:
        raise Unsupported(f"{type(exc).__name__}: {exc}") from exc
    p, q = _shape2(e.shape)
    for L, em, M in terms:  # every term of the expression's shape, its map of L's and M's width
        if L.shape[0] != p or M.shape[0] != q or em.shape != (L.shape[1], M.shape[1]):
            raise Unsupported("a term of the wrong shape")
    return _merge(terms)


def _shape2(shape: tuple[int, ...]) -> tuple[int, int]:
    if len(shape) == 2:
        return int(shape[0]), int(shape[1])
    if len(shape) == 0:
        return 1, 1
    raise Unsupported("a vector expression")


def _const(e: Any) -> np.ndarray:
    v = e.value
    if v is None:
        raise Unsupported("a constant without a value")
    a = np.asarray(v.toarray() if hasattr(v, "toarray") else v, dtype=float)
    if a.ndim == 0:
        return a.reshape(1, 1)
    if a.ndim != 2:
        raise Unsupported("a vector constant")
    return a


def _leaf_map(e: Any, maps: dict[int, np.ndarray]) -> np.ndarray:
    """The index map of a variable, possibly reshaped (cvxpy's order)."""
    from cvxpy.atoms.affine.reshape import reshape
    from cvxpy.expressions.variable import Variable

    if isinstance(e, Variable):
        em = maps.get(e.id)
        if em is None:
            raise Unsupported("a variable that is not a column of the program")
        return np.asarray(em).reshape(e.shape) if em.size else em
    if isinstance(e, reshape):
        inner = _leaf_map(e.args[0], maps)
        return inner.reshape(e.shape, order=getattr(e, "order", "F"))
    raise Unsupported(type(e).__name__)


def _terms(e: Any, maps: dict[int, np.ndarray]) -> list[Term]:
    """The linear part of ``e`` (2-D or scalar) as congruence terms."""
    from cvxpy.atoms.affine.add_expr import AddExpression
    from cvxpy.atoms.affine.binary_operators import DivExpression, MulExpression, multiply
    from cvxpy.atoms.affine.diag import diag_vec
    from cvxpy.atoms.affine.hstack import Hstack
    from cvxpy.atoms.affine.index import index
    from cvxpy.atoms.affine.promote import Promote
    from cvxpy.atoms.affine.reshape import reshape
    from cvxpy.atoms.affine.transpose import transpose
    from cvxpy.atoms.affine.unary_operators import NegExpression
    from cvxpy.atoms.affine.vstack import Vstack
    from cvxpy.expressions.variable import Variable

    if not e.variables():
        return []  # a constant: no linear part
    p, q = _shape2(e.shape)
    if isinstance(e, (Variable, reshape)):
        em = _leaf_map(e, maps).reshape(p, q)
        return [(np.eye(p), em, np.eye(q))]
    if isinstance(e, AddExpression):
        out: list[Term] = []
        for a in e.args:
            if a.variables() and _shape2(a.shape) != (p, q):
                raise Unsupported("a broadcast sum")
            out += _terms(a, maps)
        return out
    if isinstance(e, NegExpression):
        return [(-L, em, M) for L, em, M in _terms(e.args[0], maps)]
    if isinstance(e, transpose):
        if e.axes is not None and tuple(e.axes) != (1, 0):
            raise Unsupported("a permutation")
        return [(M, em.T, L) for L, em, M in _terms(e.args[0], maps)]
    if isinstance(e, (multiply, DivExpression)):  # before MulExpression: a subclass
        a, b = e.args
        if isinstance(e, DivExpression):
            if b.variables():
                raise Unsupported("a division by a variable")
            d = _const(b)
            if not np.all(d == d.flat[0]):  # a scalar, possibly promoted
                raise Unsupported("an elementwise division")
            return [(L / float(d[0, 0]), em, M) for L, em, M in _terms(a, maps)]
        var, con = (a, b) if not b.variables() else (b, a)
        if con.variables():
            raise Unsupported("a product of variables")
        C = _const(con)
        if isinstance(var, Promote) and _shape2(var.args[0].shape) == (1, 1):
            var = var.args[0]  # a scalar variable promoted to C's shape
        inner = _terms(var, maps)
        if np.all(C.flat[0] == C) and (C.size == 1 or C.shape == (p, q)):
            c = float(C.flat[0])  # a (promoted) scalar; a scalar variable is spread over (p, q)
            if _shape2(var.shape) == (p, q):
                return [(c * L, em, M) for L, em, M in inner]
            if _shape2(var.shape) != (1, 1):
                raise Unsupported("a broadcast product")
            return [(c * np.ones((p, 1)) @ L, em, np.ones((q, 1)) @ M) for L, em, M in inner]
        if _shape2(var.shape) != (1, 1) or C.shape != (p, q) or (p, q) == (1, 1):
            raise Unsupported("an elementwise product")
        U, sv, Vt = np.linalg.svd(C)  # C = sum_r sv_r u_r v_r': one term per singular value
        keep = sv > sv.max() * 1e-15
        return [
            (U[:, r : r + 1] * sv[r] @ L, em, Vt[r : r + 1].T @ M)
            for r in np.flatnonzero(keep)
            for L, em, M in inner
        ]
    if isinstance(e, MulExpression):
        lhs, rhs = e.args
        if not lhs.variables():
            C = _const(lhs)
            return [(C @ L, em, M) for L, em, M in _terms(rhs, maps)]
        if not rhs.variables():
            C = _const(rhs)
            return [(L, em, C.T @ M) for L, em, M in _terms(lhs, maps)]
        raise Unsupported("a product of variables")
    if isinstance(e, Promote):
        inner = _terms(e.args[0], maps)
        if _shape2(e.args[0].shape) != (1, 1):
            raise Unsupported("a promotion")
        return [(np.ones((p, 1)) @ L, em, np.ones((q, 1)) @ M) for L, em, M in inner]
    if isinstance(e, (Hstack, Vstack)):
        out = []
        off = 0
        for a in e.args:
            ap, aq = _shape2(a.shape)
            for L, em, M in _terms(a, maps):
                if isinstance(e, Hstack):
                    Mp = np.zeros((q, M.shape[1]))
                    Mp[off : off + aq] = M
                    out.append((L, em, Mp))
                else:
                    Lp = np.zeros((p, L.shape[1]))
                    Lp[off : off + ap] = L
                    out.append((Lp, em, M))
            off += aq if isinstance(e, Hstack) else ap
        return out
    if isinstance(e, index):
        a = e.args[0]
        key = e.key
        ap, aq = _shape2(a.shape)
        if len(a.shape) != 2 or len(key) != 2 or not all(isinstance(k, slice) for k in key):
            raise Unsupported("an index")
        if any(k.step is not None and k.step < 0 for k in key):
            raise Unsupported("a reversed slice")  # cvxpy's normalized stop -1 means "past 0"
        rows, cols = np.arange(ap)[key[0]], np.arange(aq)[key[1]]
        if (rows.size, cols.size) != (p, q):
            raise Unsupported("an index of another shape")
        return [(L[rows], em, M[cols]) for L, em, M in _terms(a, maps)]
    if isinstance(e, diag_vec):
        if getattr(e, "k", 0) != 0:
            raise Unsupported("an off-diagonal diag")
        v = _leaf_map(e.args[0], maps).ravel()
        em = np.full((v.size, v.size), -1, dtype=np.intp)
        em[np.arange(v.size), np.arange(v.size)] = v
        return [(np.eye(v.size), em, np.eye(v.size))]
    raise Unsupported(type(e).__name__)


def _merge(terms: list[Term]) -> list[Term]:
    """Terms with the same index map and the same M (or the same L) summed into one (the
    symmetrization (E + E')/2 of a symmetric variable's terms gives such pairs)."""
    for side in (2, 0):
        merged: dict[tuple[bytes, tuple[int, ...], bytes], list[Any]] = {}
        for L, em, M in terms:
            fixed = M if side == 2 else L
            if not np.any(fixed):
                continue
            scale = fixed.flat[int(np.argmax(np.abs(fixed)))]  # the side compared: unit max
            if side == 2:
                L, M = L * scale, M / scale
            else:
                L, M = L / scale, M * scale
            fixed = M if side == 2 else L
            # + 0.0: -0.0 and 0.0 are one key
            key = (em.tobytes(), em.shape, np.ascontiguousarray(fixed + 0.0).tobytes())
            if key in merged:
                if side == 2:
                    merged[key][0] = merged[key][0] + L
                else:
                    merged[key][2] = merged[key][2] + M
            else:
                merged[key] = [L, em, M]
        terms = [(L, em, M) for L, em, M in merged.values() if np.any(L) and np.any(M)]
    return terms
