"""The Schur complement of LMIs given as sums of congruence terms: :class:`CongruenceSchur`.

Why
---
ipm's Newton step needs, per PSD cone j of order k and at every iteration, the m x m block
``M_pq = tr(F_p V F_q V)`` (F_p the cone's matrix for variable p, V = T'T the NT scaling;
:mod:`lmisafe.solving.ipm`).  Formed from the data as a Gram matrix of the k(k+1)/2 rows
``svec(T F_p T')`` it costs about ``k^2 m^2 / 2`` flops per cone: at n_x = 48, N = 16 (m =
1,370, k = 50) 38 GFlop per iteration, 72 % of the solve (profile in docs/benchmarks.md).

But the LMIs of Theorem 4 are not arbitrary data.  Each is a sum of *congruence terms* in
the matrix variables X_s (W, R, Z, diag(y)):

    F(x) = F_0 + sum_s L_s X_s M_s'          e.g. (26): A_i W + W A_i' + B_i R + R'B_i' + ...

(placed in blocks: L_s, M_s are k x a_s and k x b_s; the transposed terms are terms too).
Then, by cyclicity of the trace,

    tr(F(X) V F(Y) V) = sum_{s,t} tr(X_s P_st Y_t Q_st),  P_st = M_s'V L_t,  Q_st = M_t'V L_s,

and ``tr(X P Y Q) = sum X[i,j] P[j,k] Y[k,l] Q[l,i]``: the block of M between the entries
of X_s and of Y_t is ``K[(i,j),(k,l)] = sum_c P_c[j,k] Q_c[l,i]``, summed over every cone c
and term pair with the same two variables.  That sum is *one* matrix product with inner
dimension (cones x term pairs): at n_x = 48 the W-W block is (48^2 x 64) @ (64 x 48^2),
0.7 GFlop, instead of 38.  The entries of X_s are mapped to the program's columns by an
index map ``e_s`` (``e_s[i, j]`` = the column of the variable entry, -1 for a structural
zero such as the off-diagonal of diag(y)), so a symmetric W's (i, j) and (j, i) land on one
column.

The terms are *hints*: :func:`check_terms` compares them with the cone's own data on random
points, and a cone whose terms do not reproduce it exactly (to rounding) is left to ipm's
dense path.  Tested (tests/test_congruence.py) against the dense Gram matrix.

References
----------
K. Fujisawa, M. Kojima, K. Nakata, "Exploiting sparsity in primal-dual interior-point
methods for semidefinite programming", Math. Program. 79 (1997) (the Schur complement from
the data's structure).  K. C. Toh, M. J. Todd, R. H. Tutuncu, SDPT3 (1999), sec. 4.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from lmisafe.methods.terms import Occurrences, Term, occurrences, terms_matrix

__all__ = ["CongruenceSchur", "check_terms"]


def check_terms(
    terms: Sequence[Term], mat_of: Callable[[np.ndarray], np.ndarray], m: int, rtol: float = 1e-10
) -> bool:
    """Whether the terms reproduce a cone's linear part ``mat_of(x)`` (a k x k matrix, up to
    its sign) at two random points; the terms are only a hint until this holds.  Two linear
    maps that differ agree at a random point with probability 0; the tolerance covers the
    rounding of the two readings (and a Schur block off by rounding only changes the Newton
    direction, which the independent check of the result does not rely on)."""
    if not terms:
        return False
    k = terms[0][0].shape[0]
    for L, e, M in terms:
        if L.shape[0] != k or M.shape[0] != k or e.shape != (L.shape[1], M.shape[1]):
            return False
        if e.size and int(e.max()) >= m:
            return False
    rng = np.random.default_rng(20261215)
    sign = 0.0
    for _ in range(2):
        x = rng.standard_normal(m)
        want, got = mat_of(x), terms_matrix(terms, x)
        if want.shape != got.shape:
            return False
        scale = max(float(np.abs(want).max()), 1e-300)
        for s in (1.0, -1.0) if sign == 0.0 else (sign,):
            if float(np.abs(want - s * got).max()) <= rtol * scale:
                sign = s
                break
        else:
            return False
    return True


def _transposed(L: np.ndarray, M: np.ndarray, L2: np.ndarray, M2: np.ndarray) -> bool:
    """Whether L X M' = (L2 X' M2')' on every cone of the batch (stacked (c, k, .)): L2 = a M
    and M2 = L / a for some a per cone (the merge of terms rescales each side), to 1e-13."""
    if L.shape != M2.shape or M.shape != L2.shape:
        return False
    flat_M, flat_L2 = M.reshape(M.shape[0], -1), L2.reshape(L2.shape[0], -1)
    at = np.argmax(np.abs(flat_M), axis=1)
    den = flat_M[np.arange(len(at)), at]
    if np.any(den == 0):
        return False
    a = (flat_L2[np.arange(len(at)), at] / den)[:, None, None]
    if np.any(a == 0):
        return False
    return bool(
        np.allclose(L2, a * M, rtol=1e-13, atol=0.0)
        and np.allclose(M2, L / a, rtol=1e-13, atol=0.0)
    )


def _pairs(
    row: list[int], tmap: list[int | None], Ls: list[np.ndarray], Ms: list[np.ndarray]
) -> list[tuple[int, int, float]]:
    """The term pairs (s, t) of a batch worth forming, with their weights.

    The transposed term s* = (M_s, e_s', L_s) of s gives the same Schur block:
    tr(L_s X M_s' V L_t Y M_t' V) = tr(M_s X' L_s' V M_t Y' L_t' V) (transpose inside the
    trace, then cycle).  A symmetric LMI E + E' holds every term with its transpose, so of
    the pairs (s, t) and (s*, t*) one is formed, counted twice: half the products."""
    star: list[int | None] = []
    for s in range(len(row)):
        found = [
            t
            for t, et in enumerate(row)
            if tmap[s] == et and _transposed(Ls[s], Ms[s], Ls[t], Ms[t])
        ]
        star.append(found[0] if len(found) == 1 else None)
    star = [t if t is not None and star[t] == s else None for s, t in enumerate(star)]
    out = []
    n = len(row)
    for s in range(n):
        for t in range(n):
            ss, tt = star[s], star[t]
            if ss is None or tt is None:
                out.append((s, t, 1.0))
            elif (s, t) < (ss, tt):
                out.append((s, t, 2.0))
            elif (s, t) == (ss, tt):
                out.append((s, t, 1.0))
    return out


class CongruenceSchur:
    """``sum_j [tr(F_p V_j F_q V_j)]_pq`` for cones whose linear parts are congruence terms
    (module docstring); :meth:`add` adds it to an m x m matrix for given V_j.

    Cones with the same terms up to the values of L and M (the N vertices of (26)) are
    stacked, so each term pair costs one batched product over those cones."""

    def __init__(self, m: int, cones: Sequence[Sequence[Term]]) -> None:
        self.m = m
        keys: dict[tuple[tuple[int, ...], bytes], int] = {}
        self.maps: list[np.ndarray] = []  # index map per id
        #: per index map: its columns and the entries holding each (terms.occurrences)
        self.occ: list[Occurrences] = []
        batches: dict[tuple[Any, ...], list[int]] = {}
        ids: list[list[int]] = []
        for j, terms in enumerate(cones):
            row = []
            for _, e, _ in terms:
                e = np.ascontiguousarray(e, dtype=np.intp)
                key = (e.shape, e.tobytes())
                if key not in keys:
                    keys[key] = len(self.maps)
                    self.maps.append(e)
                    self.occ.append(occurrences(e))
                row.append(keys[key])
            ids.append(row)
            k = terms[0][0].shape[0]
            batches.setdefault((k, tuple(row)), []).append(j)
        #: per batch: the cones' positions, the index-map ids, L and M stacked over the cones,
        #: and the term pairs (s, t, weight) to form (see :func:`_pairs`)
        self.batches: list[
            tuple[
                list[int],
                list[int],
                list[np.ndarray],
                list[np.ndarray],
                list[tuple[int, int, float]],
            ]
        ] = []
        transposed = {
            (e.shape, e.tobytes()): keys.get((e.T.shape, e.T.copy().tobytes())) for e in self.maps
        }
        for (_, row), members in batches.items():
            Ls = [
                np.stack([np.asarray(cones[j][s][0], float) for j in members])
                for s in range(len(row))
            ]
            Ms = [
                np.stack([np.asarray(cones[j][s][2], float) for j in members])
                for s in range(len(row))
            ]
            tmap = [transposed[(self.maps[e].shape, self.maps[e].tobytes())] for e in row]
            self.batches.append((members, list(row), Ls, Ms, _pairs(row, tmap, Ls, Ms)))

    def add(self, out: np.ndarray, Vs: Sequence[np.ndarray]) -> None:
        """out += sum over the cones of tr(F_p V F_q V) (V = ``Vs[j]``, symmetric)."""
        groups: dict[tuple[int, int], tuple[list[np.ndarray], list[np.ndarray]]] = {}
        for members, row, Ls, Ms, pairs in self.batches:
            V = np.stack([Vs[j] for j in members])
            MV = [np.matmul(M.transpose(0, 2, 1), V) for M in Ms]  # M_s' V, (c, b_s, k)
            for s, t, weight in pairs:
                Ps, Qs = groups.setdefault((row[s], row[t]), ([], []))
                P = np.matmul(MV[s], Ls[t])  # P_st = M_s' V L_t  (c, b_s, a_t)
                Ps.append(P * weight if weight != 1.0 else P)
                Qs.append(np.matmul(MV[t], Ls[s]))  # Q_st = M_t' V L_s  (c, b_t, a_s)
        for (es, et), (Ps, Qs) in groups.items():
            a_s, b_s = self.maps[es].shape
            a_t, b_t = self.maps[et].shape
            P = np.concatenate(Ps).reshape(-1, b_s * a_t)  # [c, (j, k)]
            Q = np.concatenate(Qs).transpose(0, 2, 1).reshape(-1, a_s * b_t)  # [c, (i, l)]
            K = (Q.T @ P).reshape(a_s, b_t, b_s, a_t)  # [i, l, j, k]
            us, occ_s = self.occ[es]
            ut, occ_t = self.occ[et]
            # sum over the entries (i, j) of column p, then over the entries (k, l) of q
            _, I0, J0 = occ_s[0]
            G = K[I0, :, J0, :]  # [p, l, k]
            for rows, Ir, Jr in occ_s[1:]:
                G[rows] += K[Ir, :, Jr, :]
            _, K0, L0 = occ_t[0]
            G2 = G[:, L0, K0]  # [p, q]
            for rows, Kr, Lr in occ_t[1:]:
                G2[:, rows] += G[:, Lr, Kr]
            out[np.ix_(us, ut)] += G2
