"""The largest initial set any controller can keep safe: a viability kernel by hj-reachability.

For the polytopic plant x' = A(α) x + B(α) u with |u_j| <= mu_0(j) and S the safe set, the
discriminating (viability) kernel Viab(S) is the set of states from which some feedback keeps
x(t) in S for all t >= 0 whatever α(t) ∈ Λ_N does.  No controller of any structure (linear or
not, static or dynamic) can certify an initial set I(h) that is not inside it, so

    h_any = max {h : I(h) ⊆ Viab(S)}

bounds every certificate from above.  Viab(S) is the zero superlevel set of the value V(x) =
lim_{T->inf} V(x, -T) of the reach-avoid game with l(x) = 1 - (safe level of x) (positive
inside S, :func:`lmisafe.studies.simulate.safety_levels`), the controller maximizing and α
minimizing: hj-reachability (JAX; Bansal et al.) solves its Hamilton-Jacobi-Isaacs equation
with the backward-reachable-tube postprocessor (V(x, t) <= l(x)), on a uniform grid of the
box that encloses S (5 % wider), in float32.  The backward horizon grows in steps of
:data:`HORIZON_STEP` until h_any changes by less than :data:`SETTLED` between two steps.

The Hamiltonian is max_u min_i p'(A_i x + B_i u): the controller picks u first, α answers; for a
common B (one vertex, or B(α) = B) it equals the game's value; for B_i that differ it lets the
controller also know α at each instant, which can only enlarge the kernel (still an upper bound
on what any controller can certify).

h_any is read along rays: on each of :data:`RAYS` directions from the origin to ∂I(1) (the start
points of :mod:`lmisafe.studies.bounds`), the first point where the interpolated V turns
negative; h_any is the smallest squared ray length.  Two grids are solved and both values are
reported with their spacing: their difference is the convergence check.

Only for n_x <= 3 and n_u <= 2 (the grid grows as points^n_x) and continuous time; refused
(exit 2) otherwise.  JAX and hj-reachability are an optional extra (``lmisafe[viability]``),
imported only here and only when called.

References
----------
J.-P. Aubin, *Viability Theory* (1991), the discriminating kernel; I. M. Mitchell, A. M. Bayen
and C. J. Tomlin, "A time-dependent Hamilton-Jacobi formulation of reachable sets for continuous
dynamic games", IEEE TAC 50(7), 2005; S. Bansal et al., hj_reachability (JAX), 2021.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lmisafe.errors import InputError
from lmisafe.model.problem import Problem
from lmisafe.studies.bounds import start_points
from lmisafe.studies.simulate import safety_levels

__all__ = ["GridResult", "ViabilityResult", "any_controller_bound", "check_supported"]

#: The largest problems the grid is built for.
MAX_STATES = 3
MAX_INPUTS = 2
#: Backward horizon added per round, and the change in h below which the kernel has settled.
HORIZON_STEP = 2.0
SETTLED = 1e-5
MAX_HORIZON = 60.0
#: Rays on which h is read, and points per ray.
RAYS = 720
RAY_POINTS = 2001
#: Rays of the kernel's outline (two states), and points per ray.
OUTLINE_RAYS = 360
#: The box is the one enclosing S, this much wider.
PAD = 0.05


@dataclass
class GridResult:
    """One grid: points per axis, spacing, h_any, the horizon at which it settled."""

    points: int
    spacing: list[float]
    h: float
    horizon: float
    settled: bool
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class ViabilityResult:
    """h_any on the finest grid, its resolution, every grid, and their difference."""

    h: float
    resolution: list[float]
    grids: list[GridResult] = field(default_factory=list)
    hamiltonian: str = ""
    #: Two states: the kernel's boundary on the finest grid, OUTLINE_RAYS points (x1, x2)
    #: by angle (each ray's first zero of the value function inside S), for ``plot --kernel``.
    outline: list[list[float]] | None = None

    @property
    def difference(self) -> float:
        return abs(self.grids[-1].h - self.grids[-2].h) if len(self.grids) > 1 else math.nan

    @property
    def note(self) -> str:
        g = self.grids
        vals = " / ".join(f"{r.h:.6g} at {r.points}^{len(r.spacing)}" for r in g)
        return (
            f"viability kernel on grids {vals}; the last two differ by {self.difference:.2g} "
            f"(grid spacing {', '.join(f'{s:.3g}' for s in self.resolution)}); {self.hamiltonian}"
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "h": self.h,
            "resolution": self.resolution,
            "grids": [r.to_dict() for r in self.grids],
            "difference": self.difference,
            "hamiltonian": self.hamiltonian,
            "note": self.note,
            "method": "hj-reachability (JAX), backward reachable tube, float32",
            "outline": self.outline,
        }


def check_supported(prob: Problem) -> None:
    """InputError (exit 2) for a problem the grid is not built for."""

    def refuse(fld: str, expected: str, found: str) -> None:
        raise InputError("", source=prob.source, field=fld, expected=expected, found=found)

    if prob.n_x > MAX_STATES:
        refuse(
            "system",
            f"at most {MAX_STATES} states for --any-controller (a grid of points^n_x; above "
            "that only the gain bound is computed)",
            f"{prob.n_x} states",
        )
    if prob.n_u > MAX_INPUTS:
        refuse("system", f"at most {MAX_INPUTS} inputs for --any-controller", f"{prob.n_u}")
    if prob.u_max is None:
        refuse(
            "saturation.u_max",
            "input limits (without them a controller is unbounded)",
            "no saturation section",
        )
    if prob.time.kind != "continuous":
        refuse("time.kind", "continuous for --any-controller", prob.time.kind)
    if prob.structure != "state":
        refuse(
            "controller",
            "a state-feedback problem for --any-controller (the kernel of an output or "
            "dynamic loop's plant is not implemented)",
            prob.structure,
        )


def _import() -> Any:
    try:
        import hj_reachability as hj
        import jax  # noqa: F401
    except ImportError as e:
        raise InputError(
            "",
            source="bound",
            field="--any-controller",
            expected="the viability extra installed (pip install 'lmisafe[viability]')",
            found=f"not importable ({e})",
        ) from None
    return hj


def _box(prob: Problem) -> tuple[np.ndarray, np.ndarray]:
    """The box enclosing S = E(S, s) (or its enclosing ellipsoid), PAD wider."""
    half = np.sqrt(prob.s * np.diag(np.linalg.inv(prob.S)))
    faces = prob.safe_faces
    if faces is not None and not prob.S_given and getattr(faces, "box", None) is not None:
        half = np.minimum(half, np.asarray(faces.box, dtype=float))
    half = half * (1.0 + PAD)
    return -half, half


def any_controller_bound(prob: Problem, grids: tuple[int, ...] = (101, 201)) -> ViabilityResult:
    """h_any = max {h : I(h) ⊆ Viab(S)} on each grid (module docstring).

    Parameters
    ----------
    prob : Problem
        The plant, I, S and mu_0 (``initial.h`` is not read).
    grids : tuple of int
        Points per axis of each grid, coarse to fine (two or more: the convergence check).

    Returns
    -------
    ViabilityResult
    """
    check_supported(prob)
    hj = _import()
    import jax
    import jax.numpy as jnp

    n, N = prob.n_x, prob.N
    assert prob.u_max is not None
    As = jnp.asarray(np.stack(prob.A), dtype=jnp.float32)
    Bs = jnp.asarray(np.stack(prob.B), dtype=jnp.float32)
    mu = jnp.asarray(prob.u_max, dtype=jnp.float32)
    common_B = all(np.array_equal(prob.B[0], b) for b in prob.B)

    class Polytopic(hj.Dynamics):  # type: ignore[name-defined]
        """x' = Σ d_i (A_i x + B_i u), u in the box |u_j| <= mu_0(j), d a vertex of Λ_N."""

        def __init__(self) -> None:
            super().__init__(
                "max", "min", hj.sets.Box(-mu, mu), hj.sets.Box(jnp.zeros(N), jnp.ones(N))
            )

        def __call__(self, x: Any, u: Any, d: Any, t: Any) -> Any:
            return jnp.einsum("i,ijk,k->j", d, As, x) + jnp.einsum("i,ijk,k->j", d, Bs, u)

        def optimal_control_and_disturbance(self, x: Any, t: Any, p: Any) -> Any:
            pb = jnp.einsum("j,ijk->ik", p, Bs)  # N x n_u: p'B_i
            value = jnp.einsum("j,ijk,k->i", p, As, x) + jnp.abs(pb) @ mu
            i = jnp.argmin(value)  # α answers the best u of each vertex: min_i max_u
            return mu * jnp.sign(pb[i]), jax.nn.one_hot(i, N)

        def partial_max_magnitudes(self, x: Any, t: Any, v: Any, box: Any) -> Any:
            drift = jnp.max(jnp.abs(jnp.einsum("ijk,k->ij", As, x)), axis=0)
            return drift + jnp.max(jnp.abs(Bs) @ mu, axis=0)

    dyn = Polytopic()
    lo, hi = _box(prob)
    rng = np.random.default_rng(0)
    U = start_points(prob, RAYS if n > 1 else 2, rng)
    h_geo = float(1.0 / safety_levels(prob, U).max())
    r = np.linspace(0.0, math.sqrt(h_geo), RAY_POINTS)
    rays = r[None, :, None] * U[:, None, :]  # rays x points x n
    settings = hj.SolverSettings.with_accuracy(
        "very_high", hamiltonian_postprocessor=hj.solver.backwards_reachable_tube
    )
    out: list[GridResult] = []
    for points in grids:
        t0 = time.perf_counter()
        grid = hj.Grid.from_lattice_parameters_and_boundary_conditions(
            hj.sets.Box(jnp.asarray(lo), jnp.asarray(hi)), (points,) * n
        )
        X = np.asarray(grid.states).reshape(-1, n)
        l_vals = jnp.asarray(
            (1.0 - safety_levels(prob, X)).reshape((points,) * n), dtype=jnp.float32
        )
        interp = jax.jit(jax.vmap(jax.vmap(grid.interpolate, in_axes=(None, 0)), in_axes=(None, 0)))
        V, t, h_prev, h, settled = l_vals, 0.0, math.inf, math.inf, False
        while -t < MAX_HORIZON:
            V = hj.step(settings, dyn, grid, t, V, t - HORIZON_STEP, progress_bar=False)
            t -= HORIZON_STEP
            h = _h_on_rays(np.asarray(interp(V, jnp.asarray(rays, dtype=jnp.float32))), r, h_geo)
            if abs(h - h_prev) <= SETTLED * max(h, 1e-12):
                settled = True
                break
            h_prev = h
        spacing = [float(s) for s in (hi - lo) / (points - 1)]
        out.append(GridResult(points, spacing, h, -t, settled, time.perf_counter() - t0))
    outline = None
    if n == 2:  # the finest grid's kernel, by angle, up to S's boundary on each ray
        ang = np.linspace(0.0, 2 * math.pi, OUTLINE_RAYS, endpoint=False)
        D = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        reach = 1.0 / np.sqrt(safety_levels(prob, D))  # S's radius along each direction
        s = np.linspace(0.0, 1.0, RAY_POINTS)
        pts = D[:, None, :] * (reach[:, None, None] * s[None, :, None])
        Vr = np.asarray(interp(V, jnp.asarray(pts, dtype=jnp.float32)))
        outline = [(D[k] * reach[k] * _first_zero(Vr[k], s)).tolist() for k in range(OUTLINE_RAYS)]
    ham = (
        "Hamiltonian max_u min_α (the game's value: B common to every vertex)"
        if common_B
        else "Hamiltonian min_i max_u (the controller also knows α: an upper bound)"
    )
    return ViabilityResult(
        h=out[-1].h, resolution=out[-1].spacing, grids=out, hamiltonian=ham, outline=outline
    )


def _first_zero(v: np.ndarray, s: np.ndarray) -> float:
    """The first s at which v (samples along a ray) turns negative, interpolated; the
    ray's end if it never does."""
    bad = np.flatnonzero(v < 0)
    if not len(bad):
        return float(s[-1])
    j = int(bad[0])
    if j == 0:
        return 0.0
    return float(s[j - 1] + (s[j] - s[j - 1]) * v[j - 1] / (v[j - 1] - v[j]))


def _h_on_rays(V: np.ndarray, r: np.ndarray, h_geo: float) -> float:
    """The smallest squared radius at which V (rays x points) first turns negative, located
    by linear interpolation between the two samples around the sign change; h_S if none."""
    bad = V < 0
    best = h_geo
    for k in np.nonzero(bad.any(axis=1))[0]:
        j = int(np.argmax(bad[k]))
        if j == 0:
            return 0.0
        v0, v1 = float(V[k, j - 1]), float(V[k, j])
        rc = r[j - 1] + (r[j] - r[j - 1]) * v0 / (v0 - v1)
        best = min(best, float(rc * rc))
    return best
