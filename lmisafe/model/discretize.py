"""Zero-order-hold discretization of a continuous polytopic problem (``lmisafe discretize``).

For a sampling period T > 0 and a continuous vertex (A_i, B_i), the zero-order hold (ZOH)
gives the discrete-time vertex

    A_d = e^{A T},  B_d = int_0^T e^{A t} dt B,   both read off
    exp([[A, B], [0, 0]] T) = [[A_d, B_d], [0, I]]                   (Van Loan, 1978)

(scipy's ``expm`` of the augmented matrix: no inverse of A, so singular A is fine).

ZOH of the vertices is not the ZOH of the polytope
--------------------------------------------------
e^{A(alpha) T} is not affine in alpha, so the ZOH of A(alpha) = sum_i alpha_i A_i is in
general *not* in the convex hull of the ZOH'd vertices: a discrete certificate of the
polytope conv{(A_d,i, B_d,i)} says nothing, strictly, about the plant at an interior alpha.
:func:`discretize` measures the gap: at sampled alpha (every edge midpoint of the simplex and
``samples`` random points, seeded) it computes the distance, in the Frobenius norm of
[A_d B_d], from ZOH(A(alpha), B(alpha)) to the hull of the discrete vertices, by a
non-negative least-squares problem (scipy ``nnls`` with the weighted row sum(lambda) = 1,
then lambda renormalized, so each reported distance is attained by a point of the hull: an
upper bound on the true distance at that alpha).  The gap is O(T^2) (e^{A T} = I + A T +
O(T^2) is affine in alpha to first order).

The remedy implemented: a finer grid of the simplex (``refine`` m >= 1)
-----------------------------------------------------------------------
The discrete problem gets as vertices the ZOH at every point of the simplex lattice of
order m (alpha with entries k_i / m, sum k_i = m; m = 1: the vertices themselves), so the
hull passes through the true ZOH at every lattice point, and the gap (an interpolation error
between lattice points) shrinks like 1/m^2.  The gap is measured again, at *fresh* random
samples (another seed) and the midpoints of the lattice edges, and reported.

What a certificate of the output then covers: exactly the discrete polytope of the listed
vertices, for constant or (method permitting) time-varying alpha(k) in it, as ``verify``
proves.  It covers the sampled continuous plant at a given alpha when that plant's ZOH lies
in the hull; the sampled distances say how far it was found to be outside (a sampled
measurement, not a proof: the distance between samples is not bounded).

Parametric systems (:mod:`lmisafe.model.uncertainty`) are discretized as the polytope of
their vertices (alpha in the simplex; for multi-affine entries that polytope contains the
plant over the parameter box, so the samples are over a superset of the plant): the output
lists the ZOH'd vertices explicitly, without the parameter declaration (the ZOH'd vertices
are not the declared expressions).

This module imports scipy (``expm``, ``nnls``), not cvxpy.

References
----------
C. F. Van Loan, "Computing integrals involving the matrix exponential", IEEE Trans.
Automat. Control 23(3):395-404, 1978.  G. F. Franklin, J. D. Powell and M. Workman,
*Digital Control of Dynamic Systems*, 3rd ed., 1998, sec. 4.3 (ZOH equivalents).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import combinations
from typing import Any

import numpy as np

from lmisafe.errors import InputError
from lmisafe.model.problem import LIMITS, MAGNITUDE, Problem

__all__ = ["DiscretizeReport", "discretize", "simplex_lattice", "zoh"]

#: Bounds on the options (checked before any work).
MAX_REFINE = 64
MAX_SAMPLES = 100_000


def zoh(A: np.ndarray, B: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """(A_d, B_d) of the zero-order hold with period ``step`` (module docstring)."""
    from scipy.linalg import expm

    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A * step, B * step
    E = expm(M)
    return E[:n, :n], E[:n, n:]


def simplex_lattice(N: int, m: int) -> list[np.ndarray]:
    """The points alpha = k / m of the simplex, k_i >= 0 integers with sum m: the N vertices
    first (in order), then the others (lexicographic in k)."""
    out = [np.eye(N)[i] for i in range(N)]
    if m <= 1:
        return out
    # stars and bars: the bar positions among m + N - 1 slots
    for bars in combinations(range(m + N - 1), N - 1):
        edges = (-1, *bars, m + N - 1)
        k = np.array([edges[i + 1] - edges[i] - 1 for i in range(N)], dtype=float)
        if k.max() < m:  # not a vertex
            out.append(k / m)
    return out


def _lattice_size(N: int, m: int) -> int:
    return math.comb(m + N - 1, N - 1) if m > 1 else N


def _hull_distance(V: np.ndarray, v: np.ndarray, weight: float) -> float:
    """An upper bound on the distance from v to conv(columns of V): NNLS with the row
    weight * (sum(lambda) - 1), lambda renormalized, distance of that hull point."""
    from scipy.optimize import nnls

    Aug = np.vstack([V, weight * np.ones((1, V.shape[1]))])
    rhs = np.concatenate([v, [weight]])
    lam, _ = nnls(Aug, rhs, maxiter=50 * V.shape[1])
    total = float(lam.sum())
    lam = lam / total if total > 0 else np.full(V.shape[1], 1.0 / V.shape[1])
    return float(np.linalg.norm(V @ lam - v))


@dataclass
class DiscretizeReport:
    """What :func:`discretize` did and measured (distances in the Frobenius norm of
    [A_d B_d]; ``relative`` divides by the largest norm of a discrete vertex)."""

    step: float
    vertices_in: int
    vertices_out: int
    refine: int
    samples: int
    max_distance_vertices: float
    worst_alpha_vertices: list[float]
    max_distance_out: float
    worst_alpha_out: list[float]
    scale: float
    parametric: bool
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)

    def lines(self) -> list[str]:
        rel = self.max_distance_vertices / self.scale if self.scale > 0 else 0.0
        out = [
            f"ZOH with step T = {self.step:g} of {self.vertices_in} vertices",
            "note: the ZOH of the vertices is not the ZOH of the polytope (e^{A(alpha)T} is not "
            "affine in alpha): the sampled ZOH of A(alpha), B(alpha) can lie outside the hull "
            "of the discretized vertices",
            f"largest distance from that hull over {self.samples} sampled alpha and the edge "
            f"midpoints: {self.max_distance_vertices:.3g} (relative {rel:.3g}) at alpha = "
            f"[{', '.join(f'{a:.3g}' for a in self.worst_alpha_vertices)}]",
        ]
        if self.refine > 1:
            rel2 = self.max_distance_out / self.scale if self.scale > 0 else 0.0
            out.append(
                f"remedy (--refine {self.refine}): {self.vertices_out} vertices, the ZOH at every "
                f"point of the simplex lattice of order {self.refine}; largest distance at fresh "
                f"samples and the lattice-edge midpoints: {self.max_distance_out:.3g} "
                f"(relative {rel2:.3g})"
            )
        out.append(
            "a certificate of the output covers the discrete polytope of its listed vertices; "
            "the sampled plant at an alpha whose ZOH is outside it (distance above) is not "
            "covered (sampled, not a bound between samples)"
        )
        out.append(
            "a certificate of the output covers the sampling instants t = kT only, not the "
            "continuous trajectory between them (the state can leave S there); for that, "
            "design the continuous problem with time: {kind: sampled, step: T}"
        )
        return out + self.notes


def _check(problem: Problem, step: float, refine: int, samples: int, seed: int) -> None:
    src = problem.source

    def fail(fld: str, expected: str, found: str) -> InputError:
        return InputError("", source=src, field=fld, expected=expected, found=found)

    if problem.discrete:
        raise fail("time.kind", "continuous (a model to discretize)", "discrete")
    if problem.loop is not None and problem.loop.dynamic is not None:
        raise fail(
            "controller.dynamic",
            "a plant without a dynamic controller (discretize the plant, then give the "
            "controller's discrete-time form: how it is discretized is a design choice)",
            "a continuous-time controller",
        )
    if not (isinstance(step, int | float) and math.isfinite(step) and 0 < step <= MAGNITUDE):
        raise InputError("", field="--step", expected="a number T > 0", found=repr(step))
    if isinstance(refine, bool) or not isinstance(refine, int) or not 1 <= refine <= MAX_REFINE:
        raise InputError(
            "", field="--refine", expected=f"an integer in 1..{MAX_REFINE}", found=repr(refine)
        )
    size = _lattice_size(problem.N, refine)
    if size > LIMITS["vertices"]:
        raise InputError(
            "",
            field="--refine",
            expected=f"at most {LIMITS['vertices']} vertices after refinement",
            found=f"{size} lattice points for {problem.N} vertices and order {refine}",
        )
    if isinstance(samples, bool) or not isinstance(samples, int) or not 0 <= samples <= MAX_SAMPLES:
        raise InputError(
            "", field="--samples", expected=f"an integer in 0..{MAX_SAMPLES}", found=repr(samples)
        )
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("", field="--seed", expected="an integer >= 0", found=repr(seed))


def _system(problem: Problem, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    A = sum(a * Ai for a, Ai in zip(alpha, problem.A, strict=True))
    B = sum(a * Bi for a, Bi in zip(alpha, problem.B, strict=True))
    return np.asarray(A, dtype=float), np.asarray(B, dtype=float)


def _edge_midpoints(points: list[np.ndarray], N: int, m: int) -> list[np.ndarray]:
    """Midpoints of neighbouring lattice points (differing by e_i/m - e_j/m)."""
    if N == 1:
        return []
    out: list[np.ndarray] = []
    seen: set[tuple[int, ...]] = set()
    for a in points:
        for i in range(N):
            for j in range(N):
                if i != j and a[j] >= 1.0 / m - 1e-12:
                    b = a.copy()
                    b[i] += 0.5 / m
                    b[j] -= 0.5 / m
                    key = tuple(round(x * 2 * m) for x in b)
                    if key not in seen:
                        seen.add(key)
                        out.append(b)
    return out


def _max_distance(
    problem: Problem, step: float, verts: list[np.ndarray], alphas: list[np.ndarray]
) -> tuple[float, list[float], float]:
    """(largest distance, its alpha, scale) of the ZOH at ``alphas`` from conv(verts)."""
    V = np.column_stack(verts)
    scale = float(max(np.linalg.norm(v) for v in verts))
    weight = 1e3 * max(scale, 1.0)
    worst, at = 0.0, [0.0] * problem.N
    if problem.N == 1:
        return worst, [1.0], scale  # one vertex: the ZOH is exact
    for a in alphas:
        Ad, Bd = zoh(*_system(problem, a), step)
        d = _hull_distance(V, np.concatenate([Ad.ravel(), Bd.ravel()]), weight)
        if d > worst:
            worst, at = d, [float(x) for x in a]
    return worst, at, scale


def discretize(
    problem: Problem, step: float, *, refine: int = 1, samples: int = 200, seed: int = 0
) -> tuple[dict[str, Any], DiscretizeReport]:
    """The discrete-time problem (a mapping in the problem file's shape, ``time: {kind:
    discrete, step: T}``) and the report of the module docstring.

    The design section keeps the objective and options but not the method or formulation
    (the registry picks a discrete-time default); I, S, the limits and a given K are kept (a
    given K becomes the sampled-data gain u(k) = sat(K x(k))).

    Raises
    ------
    InputError
        A discrete problem, a step that is not a positive number, a refinement outside
        1..64 or giving more than the vertex limit, bad samples or seed (exit 2).
    """
    _check(problem, step, refine, samples, seed)
    N = problem.N
    rng = np.random.default_rng(seed)
    lattice = simplex_lattice(N, refine)
    base = [zoh(A, B, step) for A, B in zip(problem.A, problem.B, strict=True)]
    flat = [np.concatenate([Ad.ravel(), Bd.ravel()]) for Ad, Bd in base]
    probe = _edge_midpoints(simplex_lattice(N, 1), N, 1) + list(
        rng.dirichlet(np.ones(N), size=samples) if N > 1 else []
    )
    d0, at0, scale = _max_distance(problem, step, flat, probe)
    out_verts = base + [zoh(*_system(problem, a), step) for a in lattice[N:]]
    if refine > 1:
        fresh = np.random.default_rng([seed, 1])
        probe2 = _edge_midpoints(lattice, N, refine) + list(
            fresh.dirichlet(np.ones(N), size=samples) if N > 1 else []
        )
        flat2 = [np.concatenate([Ad.ravel(), Bd.ravel()]) for Ad, Bd in out_verts]
        d1, at1, _ = _max_distance(problem, step, flat2, probe2)
    else:
        d1, at1 = d0, at0
    for Ad, Bd in out_verts:
        if not (np.all(np.isfinite(Ad)) and np.all(np.isfinite(Bd))):
            raise InputError(
                "",
                source=problem.source,
                field="--step",
                expected="a step whose ZOH is finite in float64",
                found=f"T = {step:g} (e^(A T) overflows)",
            )
    data = problem.to_dict()
    data["system"] = {"vertices": [{"A": a.tolist(), "B": b.tolist()} for a, b in out_verts]}
    data["time"] = {"kind": "discrete", "step": float(step)}
    design = dict(data.get("design") or {})
    design.pop("method", None)
    design.pop("formulation", None)
    design.pop("sigma1", None)  # the discrete methods are in the exact formulation only
    data["design"] = design
    data["name"] = f"{problem.name}-zoh"
    notes = []
    if problem.disturbance is not None:
        data["disturbance"], note = _zoh_disturbance(problem, step, lattice, len(out_verts))
        notes.append(note)
    if problem.parameters is not None:
        notes.append(
            "parametric system: discretized as the polytope of its vertices (alpha in the "
            "simplex); the parameter declaration is not carried over"
        )
    rep = DiscretizeReport(
        step=float(step),
        vertices_in=N,
        vertices_out=len(out_verts),
        refine=refine,
        samples=samples,
        max_distance_vertices=d0,
        worst_alpha_vertices=at0,
        max_distance_out=d1,
        worst_alpha_out=at1,
        scale=scale,
        parametric=problem.parameters is not None,
        notes=notes,
    )
    data["description"] = (
        f"ZOH (T = {step:g}) of {problem.name} by lmisafe discretize; hull gap "
        f"{d0:.3g} at the vertices' ZOH, {d1:.3g} with --refine {refine} (sampled)"
    )
    return data, rep


def _zoh_disturbance(
    problem: Problem, step: float, lattice: list[np.ndarray], count: int
) -> tuple[dict[str, Any], str]:
    """The disturbance of the ZOH model, w held over each step like the input: E_d =
    int_0^T e^{A t} dt E (``E: input`` stays ``input``: E_d = B_d), the amplitude as it is,
    the energy divided by T (a held w has sum_k w_k'w_k = (1/T) int w'w, so a continuous
    budget delta is the discrete budget delta / T); the searched scalar is dropped (the
    discrete rho is the same level, the discrete lambda a per-step rate ~ lambda T: searched
    again).  A matrix E over several discrete vertices would differ per vertex (the file
    has one E): refused, exit 2."""
    dist = problem.disturbance
    assert dist is not None
    out: dict[str, Any] = {"E": "input"}
    if dist.spec != "input":
        if count != 1:
            raise InputError(
                "",
                source=problem.source,
                field="disturbance.E",
                expected="E: input, or one vertex (the ZOH of a matrix E differs per vertex)",
                found=f"a matrix E over {count} discrete vertices",
            )
        A, E = problem.A[0], dist.E[0]
        out["E"] = zoh(A, E, step)[1].tolist()
    if dist.kind == "energy":
        out["energy"] = dist.level / step
        note = (
            f"disturbance: w held over each step; energy sum_k w_k'w_k <= {dist.level / step:.6g} "
            f"= delta / T (delta = {dist.level:g} for the held w's integral)"
        )
    else:
        out["amplitude"] = dist.level
        note = f"disturbance: w held over each step, amplitude {dist.level:g} as given"
    return out, note


def problem_yaml(data: dict[str, Any], report: DiscretizeReport) -> str:
    """The discrete problem file's text: the report as a comment, then the mapping (floats
    written by ``repr``, so the file re-reads to the same binary numbers)."""
    from lmisafe.model.loading import problem_text

    return problem_text(data, report.lines())
