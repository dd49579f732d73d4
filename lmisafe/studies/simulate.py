"""Trajectories of the saturated closed loop (4)-(5), as a falsification test of a certificate.

For a certificate (any method, valid or not: nothing here trusts it) the closed loop

    x' = A(α) x + B(α) sat(K x),   A(α) = Σ α_i A_i,  B(α) = Σ α_i B_i,  α in Λ_N,

with the component-wise saturation sat(u_(j)) = sign(u_(j)) min(|u_(j)|, mu_0(j)) (no saturation
when the problem has none) is integrated from points on the boundary of the barrier
B = E(P(α), p) and of the initial set I = E(H, h), for every vertex system (α = e_i) and for
random α drawn uniformly from the unit simplex.  Each run records the largest x'Sx/s reached
(the trajectory left the safe set S = E(S, s) iff it exceeds 1), the largest x'P(α)x/p (the
barrier; Theorems 3-4 say it never exceeds 1), the final distance to the origin and the fraction
of time some input is saturated.

The closed loop is read from the certificate, and each trajectory integrated mode by mode (no
step straddles a kink of sat), by :mod:`lmisafe.studies.trajectories`.  A run's levels are
evaluated on the trajectory's samples (the dense output of every segment: its steps plus a
uniform grid), its first exit time is the integrator's crossing event x'Sx/s = 1, and a run
stops early when x'Sx/s reaches 100: it has left S for good.

Discrete time (issue 18).  A certificate whose problem has ``time.kind: discrete`` is
simulated by iterating its saturated map x(k+1) = A(α) x(k) + B(α) sat(K x(k)) for ``steps``
steps (default 2,000; :func:`lmisafe.studies.trajectories.iterate`, exact in float64) from
the same initial points, at the vertices and random constant α.  When the method claims
time-varying α (``Method.alpha_varying``: ``dt-theorem4``, ``dt-dilated-tv``), every
initial point is also run under two switching-α attacks: α(k) drawn anew at every step
(``switching random``), and a greedy adversary that picks at every step the vertex
maximizing the next barrier level (``switching greedy``; its ``alpha`` is the fraction of
steps spent at each vertex); :func:`switching_runs` says which barrier level they report.
Levels are read at every step; "times" are step indices.

Disturbances (issue 29).  A continuous-time certificate whose problem has a ``disturbance``
is also attacked by adversarial disturbances from the boundary of I
(:func:`disturbance_runs`): along E'Px (the direction that raises V fastest) at the amplitude
bound, or spending the energy budget at several rates, and constant along each axis; the
report's worst x'Sx/s covers them.

References
----------
M. J. Lacerda and F. A. Silva, "Safe control design for uncertain linear systems under input
saturation using Lyapunov barrier functions", eqs. (1)-(5), (10)-(12), Theorems 3 and 4.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lmisafe.errors import InputError
from lmisafe.model.sets import boundary_points, farthest_point
from lmisafe.status import Status
from lmisafe.studies.trajectories import (
    ATOL,
    RTOL,
    ClosedLoop,
    Trajectory,
    hold,
    integrate,
    iterate,
)

__all__ = [
    "ALPHA_MODES",
    "Run",
    "SimulationReport",
    "simulate",
]

ALPHA_MODES = ("vertices", "random", "both")
#: Default horizon of a discrete-time simulation, in steps.
DEFAULT_STEPS = 2000
#: A run violates safety when max x'Sx/s exceeds 1 by more than this (integration tolerance).
SAFE_TOL = 1e-6


# --------------------------------------------------------------------------- campaigns


@dataclass
class Run:
    """Statistics of one trajectory (see the module docstring)."""

    label: str
    alpha: list[float]
    start: str
    x0: list[float]
    max_safe_level: float
    max_barrier_level: float
    final_distance: float
    saturation_fraction: float
    t_end: float
    exit_time: float | None
    escaped: bool
    segments: int
    tangent_steps: int

    @property
    def violates(self) -> bool:
        return self.max_safe_level > 1.0 + SAFE_TOL

    def to_dict(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["leaves_safe_set"] = self.violates
        return d


def _fmt(v: Sequence[float]) -> str:
    return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"


@dataclass
class SimulationReport:
    """All runs of a campaign and their totals; ``return_code`` 0 safe, 1 a run left S."""

    problem: str
    method: str
    alpha_mode: str
    samples: int
    t_final: float
    seed: int
    runs: list[Run] = field(default_factory=list)
    #: Discrete time: the number of steps of each run (``t_final`` is then the same number).
    steps: int | None = None
    #: Sampled data: the continuous plant with the input held (levels between samples).
    sampled: bool = False

    @property
    def violations(self) -> list[Run]:
        return [r for r in self.runs if r.violates]

    @property
    def max_safe_level(self) -> float:
        return max(r.max_safe_level for r in self.runs)

    @property
    def max_barrier_level(self) -> float:
        return max(r.max_barrier_level for r in self.runs)

    @property
    def barrier_exceeded(self) -> list[Run]:
        return [r for r in self.runs if r.max_barrier_level > 1.0 + SAFE_TOL]

    @property
    def worst(self) -> Run:
        return max(self.runs, key=lambda r: r.max_safe_level)

    @property
    def safe(self) -> bool:
        return not self.violations

    @property
    def status(self) -> Status:
        """``pass`` (no trajectory left S) or ``fail`` (one did: the claim is falsified)."""
        return Status.PASS if self.safe else Status.FAIL

    @property
    def return_code(self) -> int:
        return self.status.exit_code

    @property
    def message(self) -> str:
        n = len(self.runs)
        if self.safe:
            return f"no trajectory left S: {n} runs, max x'Sx/s = {self.max_safe_level:.6g} <= 1"
        w = self.worst
        return (
            f"{len(self.violations)} of {n} runs left S: max x'Sx/s = {w.max_safe_level:.6g} "
            f"from x0 = {_fmt(w.x0)} ({w.label}, alpha = {_fmt(w.alpha)}, start on the "
            f"boundary of {w.start}, first exit at t = {w.exit_time or 0.0:.4g})"
        )

    def totals(self) -> dict[str, Any]:
        total_t = sum(r.t_end for r in self.runs)
        return {
            "runs": len(self.runs),
            "violations": len(self.violations),
            "max_safe_level": self.max_safe_level,
            "max_barrier_level": self.max_barrier_level,
            "barrier_exceeded": len(self.barrier_exceeded),
            "max_final_distance": max(r.final_distance for r in self.runs),
            "saturation_fraction": (
                sum(r.saturation_fraction * r.t_end for r in self.runs) / total_t
                if total_t > 0
                else 0.0
            ),
            "escaped": sum(r.escaped for r in self.runs),
            "tangent_steps": sum(r.tangent_steps for r in self.runs),
        }

    def to_dict(self, runs: bool = True) -> dict[str, Any]:
        d: dict[str, Any] = {
            "problem": self.problem,
            "method": self.method,
            "safe": self.safe,
            "message": self.message,
            "alpha": self.alpha_mode,
            "samples": self.samples,
            "t_final": self.t_final,
            "seed": self.seed,
            "tolerance": {"rtol": RTOL, "atol": ATOL, "safe_level": SAFE_TOL},
            **self.totals(),
            "worst": self.worst.to_dict(),
        }
        if self.steps is not None:
            d["time"] = "discrete"
            d["steps"] = self.steps
        elif self.sampled:
            d["time"] = (
                "sampled: the continuous plant with u held over each period, x'Sx/s over "
                "the continuous time between samples (exact flow, 200 points per period), "
                "the barrier level at the sampling instants"
            )
        if runs:
            d["per_run"] = [r.to_dict() for r in self.runs]
        return d


def alphas(
    loop: ClosedLoop, mode: str, rng: np.random.Generator, count: int | None = None
) -> list[tuple[str, np.ndarray]]:
    """The parameter values to simulate: the vertices e_i and/or ``count`` (default N)
    random α, uniform on the unit simplex Λ_N (Dirichlet(1, ..., 1)).  With N = 1 every α is
    the single vertex, so random draws are not repeated."""
    if mode not in ALPHA_MODES:
        raise InputError("", field="--alpha", expected=" or ".join(ALPHA_MODES), found=repr(mode))
    N = loop.problem.N
    out: list[tuple[str, np.ndarray]] = []
    if mode in ("vertices", "both") or N == 1:
        out += [(f"vertex {i + 1}", loop.vertex_alpha(i)) for i in range(N)]
    if mode in ("random", "both") and N > 1:
        draws = rng.dirichlet(np.ones(N), size=count or N)
        out += [(f"random {k + 1}", a) for k, a in enumerate(draws)]
    return out


def initial_points(
    loop: ClosedLoop, alpha: np.ndarray, samples: int, seed: int
) -> list[tuple[str, np.ndarray]]:
    """``samples`` points on the boundary of B(α) = E(P(α), p) and as many on the boundary
    of I = E(H, h), each evenly spread in the set's own coordinates
    (:func:`~lmisafe.model.sets.boundary_points`), in the same (seeded) directions for every
    α; then the worst-case starts (issue 31): on ∂B(α) the maximisers of |K_j x|, |x_k|, the
    safe faces and x'Sx/s (:meth:`~lmisafe.studies.trajectories.ClosedLoop.worst_starts`),
    and on ∂I the points with the largest x'Sx/s (an ellipsoid's pair; a polytope's vertices
    come first anyway)."""
    prob = loop.problem
    pts = [("B", x) for x in loop.boundary(alpha, samples, np.random.default_rng([seed, 0]))]
    pts += [(f"B ({what})", x) for what, x in loop.worst_starts(alpha)]
    rng = np.random.default_rng([seed, 1])
    if prob.initial_polytope is not None:  # its vertices first, then its boundary
        pts += [("I", x) for x in polytope_points(prob.initial_polytope, prob.h, samples, rng)]
    else:
        pts += [("I", x) for x in boundary_points(prob.H, prob.h, samples, rng)]
        if prob.S_given:
            x = farthest_point(prob.S / prob.s, prob.H, prob.h)
            pts += [("I (closest to leaving S)", x), ("I (closest to leaving S)", -x)]
    if prob.n_set < prob.n_x:  # a dynamic controller starts at rest: (x0, xc = 0)
        pad = np.zeros(prob.n_x - prob.n_set)
        pts = [(k, x if not k.startswith("I") else np.concatenate([x, pad])) for k, x in pts]
    return pts


def polytope_points(poly: Any, h: float, count: int, rng: np.random.Generator) -> list[np.ndarray]:
    """``count`` points of a polytope initial set I(h) = sqrt(h) conv{v_j}
    (:mod:`lmisafe.model.polyhedra`): its vertices (a box's with both signs), then points on
    its boundary (a box: one coordinate at +-b_k, the others uniform; listed vertices: a
    random convex combination of two vertices, on an edge or inside)."""
    r = math.sqrt(h)
    corners = [r * v for v in poly.points]
    if poly.box is not None:
        corners += [-c for c in corners]
    out = corners[:count]
    while len(out) < count:
        if poly.box is not None:
            b = r * poly.box
            x = rng.uniform(-b, b)
            k = int(rng.integers(len(b)))
            x[k] = b[k] * (1.0 if rng.random() < 0.5 else -1.0)
        else:
            i, j = rng.integers(len(corners), size=2)
            t = rng.random()
            x = t * corners[i] + (1 - t) * corners[j]
        out.append(x)
    return out


def safety_levels(prob: Any, x: np.ndarray) -> np.ndarray:
    """Per row of x, how far into the safe set it is: <= 1 inside, > 1 outside.  The
    ellipsoid's x'Sx/s (when the file gives S) and, for each face f'x <= g, max(0, f'x/g)^2
    (the square keeps the scale of x'Sx/s; the sign keeps a half-space a half-space)."""
    levels = []
    x = x[:, : prob.n_set]  # the sets constrain the plant's states (lmisafe.model.loop)
    if prob.S_given:
        levels.append(np.einsum("ij,jk,ik->i", x, prob.S / prob.s, x))
    faces = prob.safe_faces
    if faces is not None:
        F, g = faces.inequalities()  # a box's rows both ways, a half-space one way
        ratio = (x @ F.T) / g
        levels.append((np.maximum(ratio, 0.0) ** 2).max(axis=1))
    return np.max(np.vstack(levels), axis=0)


def run_one(
    loop: ClosedLoop,
    label: str,
    alpha: np.ndarray,
    start: str,
    x0: np.ndarray,
    t_final: float,
    *,
    steps: int = DEFAULT_STEPS,
    schedule: Any = None,
) -> tuple[Run, Trajectory]:
    """Integrate one trajectory (discrete time: iterate ``steps`` steps, at the constant
    ``alpha`` or along ``schedule``, see :func:`~lmisafe.studies.trajectories.iterate`) and
    compute its statistics."""
    prob = loop.problem
    A, B = loop.system(alpha)
    Sn = np.zeros((prob.n_x, prob.n_x))  # x'Sx/s on the plant's states (model.loop)
    Sn[: prob.n_set, : prob.n_set] = prob.S / prob.s
    if prob.discrete:
        tr = iterate(
            schedule if schedule is not None else [(A, B)], loop.K, prob.u_max, x0, steps, Sn
        )
    elif prob.time.sampled:  # the continuous plant, u held over each period (issue 26)
        assert prob.time.step is not None
        periods = max(1, math.ceil(t_final / prob.time.step))
        tr = hold(A, B, loop.K, prob.u_max, x0, prob.time.step, periods, Sn)
    else:
        tr = integrate(A, B, loop.controller, prob.u_max, x0, t_final, Sn)
    return run_statistics(loop, label, alpha, start, x0, tr), tr


def run_statistics(
    loop: ClosedLoop, label: str, alpha: np.ndarray, start: str, x0: np.ndarray, tr: Trajectory
) -> Run:
    """One run's statistics from its trajectory: the largest safety level (S) and barrier
    level (B, at the sampling instants for a sampled-data barrier), the exit time (the
    integrator's event, else the first grid point outside S), saturation, the end."""
    safe_lv = safety_levels(loop.problem, tr.x)
    # a sampled-data barrier is claimed at the sampling instants (S between them)
    bar_lv = loop.levels(alpha, tr.x if tr.samples is None else tr.x[tr.samples])
    t_end = float(tr.t[-1])
    exit_time = tr.exit_time
    if exit_time is None and safe_lv.max() > 1.0:  # a crossing inside one step, seen on the grid
        exit_time = float(tr.t[int(np.argmax(safe_lv > 1.0))])
    return Run(
        label=label,
        alpha=[float(a) for a in alpha],
        start=start,
        x0=[float(v) for v in x0],
        max_safe_level=float(safe_lv.max()),
        max_barrier_level=float(bar_lv.max()),
        final_distance=float(np.linalg.norm(tr.x[-1])),
        saturation_fraction=tr.saturated_time / t_end if t_end > 0 else 0.0,
        t_end=t_end,
        exit_time=exit_time,
        escaped=tr.escaped,
        segments=tr.segments,
        tangent_steps=tr.tangent_steps,
    )


#: Documented bounds on a simulation request (checked before any integration).
MAX_SAMPLES = 10_000
MAX_T_FINAL = 1e6
MAX_STEPS = 1_000_000


def check_run_options(samples: int, t_final: float, seed: int, steps: int = DEFAULT_STEPS) -> None:
    """InputError (exit 2) for options outside the documented bounds."""
    if isinstance(steps, bool) or not isinstance(steps, int) or not 1 <= steps <= MAX_STEPS:
        raise InputError(
            "", field="--steps", expected=f"an integer in 1..{MAX_STEPS}", found=repr(steps)
        )
    if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= MAX_SAMPLES:
        raise InputError(
            "", field="--samples", expected=f"an integer in 1..{MAX_SAMPLES}", found=repr(samples)
        )
    if not (
        isinstance(t_final, int | float) and math.isfinite(t_final) and 0 < t_final <= MAX_T_FINAL
    ):
        raise InputError(
            "", field="--t-final", expected=f"a number in (0, {MAX_T_FINAL:g}]", found=repr(t_final)
        )
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("", field="--seed", expected="an integer >= 0", found=repr(seed))


def simulate(
    loop: ClosedLoop,
    *,
    samples: int = 20,
    alpha: str = "both",
    t_final: float = 20.0,
    seed: int = 0,
    steps: int = DEFAULT_STEPS,
) -> SimulationReport:
    """Simulate the closed loop from ``samples`` points on the boundary of B and of I, for
    every α of ``alpha`` (vertices / random / both).  A discrete-time certificate is
    iterated ``steps`` steps (``t_final`` is not used), with the switching-α attacks when its
    method claims time-varying α (module docstring).

    Returns
    -------
    SimulationReport
        Per-run statistics and totals; ``return_code`` 1 when a trajectory left S.
    """
    check_run_options(samples, t_final, seed, steps)
    rng = np.random.default_rng(seed)
    discrete = loop.problem.discrete
    rep = SimulationReport(
        problem=loop.problem.name,
        method=loop.method,
        alpha_mode=alpha,
        samples=samples,
        t_final=float(steps if discrete else t_final),
        seed=seed,
        steps=steps if discrete else None,
        sampled=loop.problem.time.sampled,
    )
    for label, a in alphas(loop, alpha, rng):
        for start, x0 in initial_points(loop, a, samples, seed):
            run, _ = run_one(loop, label, a, start, x0, float(t_final), steps=steps)
            rep.runs.append(run)
    if discrete and claims_varying_alpha(loop) and loop.problem.N > 1:
        rep.runs += switching_runs(loop, samples, seed, steps)
    if loop.problem.disturbance is not None and not loop.problem.time.sampled:
        horizon = float(steps) if discrete else float(t_final)
        rep.runs += disturbance_runs(loop, alpha, samples, seed, horizon)
    return rep


#: The energy budget delta is spent at |w| = sqrt(delta / tau) over [0, tau], for tau these
#: fractions of the horizon (fast and slow spending).
ENERGY_FRACTIONS = (0.005, 0.025, 0.1, 0.4)
#: At most this many starting points on the boundary of I for the disturbance attacks.
DISTURBANCE_STARTS = 8


def disturbance_runs(
    loop: ClosedLoop, alpha: str, samples: int, seed: int, t_final: float
) -> list[Run]:
    """Adversarial disturbances (issue 29) against a certificate whose problem has one, from
    points on the boundary of I (what the certificate is about: under disturbance, not
    every point of B is a valid start), at every alpha of ``alpha``:

    * along E'Px / |E'Px|, the direction that raises V = x'Px fastest: at the amplitude
      bound |w| = wbar for all t, or spending the energy budget delta at |w| = sqrt(delta/tau)
      over [0, tau] for the taus of :data:`ENERGY_FRACTIONS` (then w = 0);
    * constant along each axis, +-e_j, at the same magnitudes.

    Each run reports x'Sx/s (safety) and x'Px/p (the barrier; both must stay <= 1).
    Discrete time: ``t_final`` is the number of steps, the energy is spent over the first
    tau steps (|w_k| = sqrt(delta / tau)), and "along E'Px" is along E'P x+ with
    x+ = A x + B sat(Kx), the direction that raises V(x(k+1)) most."""
    from lmisafe.studies.trajectories import integrate_disturbed, iterate_disturbed

    prob = loop.problem
    dist = prob.disturbance
    assert dist is not None
    rng = np.random.default_rng(seed)
    starts = [
        x for tag, x in initial_points(loop, loop.vertex_alpha(0), samples, seed) if tag == "I"
    ]
    starts = starts[: min(samples, DISTURBANCE_STARTS)]
    m = dist.n_w
    plans: list[tuple[float | None, float]]
    discrete = prob.discrete
    if dist.kind == "energy":
        taus = [
            max(1.0, float(round(t_final * f))) if discrete else t_final * f
            for f in ENERGY_FRACTIONS
        ]
        plans = [(tau, float(np.sqrt(dist.level / tau))) for tau in taus]
    else:
        plans = [(None, dist.level)]
    out: list[Run] = []
    for label, a in alphas(loop, alpha, rng):
        A, B = loop.system(a)
        E = np.asarray(sum(ai * Ei for ai, Ei in zip(a, dist.E, strict=True)), dtype=float)
        P = loop.barrier_matrix(a) / loop.p
        for tau, size in plans:
            ahead = (A, B, loop.K, prob.u_max) if discrete else None
            laws: list[tuple[str, Any]] = [("along E'Px", _gradient_law(E, P, size, tau, ahead))]
            for j in range(m):
                for sign in (1.0, -1.0):
                    w = np.zeros(m)
                    w[j] = sign * size
                    laws.append(
                        (f"constant {'+' if sign > 0 else '-'}e{j + 1}", _constant_law(w, tau))
                    )
            when = "" if tau is None else f", energy spent over [0, {tau:g}]"
            for name, law in laws:
                for x0 in starts:
                    if discrete:
                        tr = iterate_disturbed(A, B, E, loop.K, prob.u_max, x0, int(t_final), law)
                        out.append(
                            run_statistics(
                                loop, f"{label}, {dist.kind} {name}{when}", a, "I", x0, tr
                            )
                        )
                        continue
                    tr = integrate_disturbed(
                        A,
                        B,
                        E,
                        loop.K,
                        prob.u_max,
                        x0,
                        t_final,
                        law,
                        breaks=() if tau is None else (tau,),
                    )
                    out.append(
                        run_statistics(loop, f"{label}, {dist.kind} {name}{when}", a, "I", x0, tr)
                    )
    return out


def _gradient_law(
    E: np.ndarray, P: np.ndarray, size: float, until: float | None, ahead: Any = None
) -> Any:
    """w along E'Px (continuous) or, with ``ahead`` = (A, B, K, u_max) of a discrete loop,
    along E'P x+ with x+ = A x + B sat(Kx), at |w| = size until ``until``."""

    def law(t: float, x: np.ndarray) -> np.ndarray:
        if until is not None and t >= until:
            return np.zeros(E.shape[1])
        y = x
        if ahead is not None:
            A, B, K, mu = ahead
            u = K @ x
            y = A @ x + B @ (u if mu is None else np.clip(u, -mu, mu))
        g = E.T @ (P @ y)
        ng = float(np.linalg.norm(g))
        return g * (size / ng) if ng > 0 else np.full(E.shape[1], size / np.sqrt(E.shape[1]))

    return law


def _constant_law(w: np.ndarray, until: float | None) -> Any:
    zero = np.zeros_like(w)

    def law(t: float, x: np.ndarray) -> np.ndarray:
        return w if until is None or t < until else zero

    return law


def claims_varying_alpha(loop: ClosedLoop) -> bool:
    """Whether the certificate's method claims time-varying α (``Method.alpha_varying``);
    an unknown method claims nothing."""
    from lmisafe.methods import REGISTRY, _load_all

    _load_all()
    m = REGISTRY.get(loop.method)
    return bool(m is not None and m.alpha_varying)


def switching_runs(loop: ClosedLoop, samples: int, seed: int, steps: int) -> list[Run]:
    """The two switching-α attacks of a discrete-time certificate (module docstring) from
    the initial points of the barrier at the first vertex, with α(0) = that vertex.

    The claim of a method with ``alpha_varying`` is x(k) ∈ B(α(k)) ⇒ x(k+1) ∈ B(α(k+1)) for
    every α(k+1), hence x(k+1) ∈ ∩_j B(e_j): a switching run's barrier level is x(0)'P_1x(0)/p
    at the start and max_j x(k)'P_j x(k)/p after it (P_j the barrier at vertex j; one common
    P for ``dt-theorem4``).  The greedy adversary picks, at every step k >= 1, the vertex
    that maximizes that level at the next step."""
    N = loop.problem.N
    verts = [loop.system(loop.vertex_alpha(i)) for i in range(N)]
    Ps = [loop.barrier_matrix(loop.vertex_alpha(i)) / loop.p for i in range(N)]
    a0 = loop.vertex_alpha(0)
    sat = np.full(loop.K.shape[0], np.inf) if loop.problem.u_max is None else loop.problem.u_max

    def level(X: np.ndarray) -> float:
        first = float(X[0] @ Ps[0] @ X[0])
        rest = max(float(np.einsum("ij,jk,ik->i", X[1:], P, X[1:]).max()) for P in Ps)
        return max(first, rest) if len(X) > 1 else first

    out: list[Run] = []
    for start, x0 in initial_points(loop, a0, samples, seed):
        rng = np.random.default_rng([seed, 3])
        draws = rng.dirichlet(np.ones(N), size=steps)
        draws[0] = a0
        schedule = [loop.system(a) for a in draws]
        run, tr = run_one(
            loop,
            "switching random",
            draws.mean(axis=0),
            start,
            x0,
            0.0,
            steps=steps,
            schedule=schedule,
        )
        run.max_barrier_level = level(tr.x)
        out.append(run)
        counts = np.zeros(N)

        def greedy(k: int, x: np.ndarray, counts: np.ndarray = counts) -> tuple[Any, Any]:
            i = 0
            if k > 0:
                v = np.clip(loop.K @ x, -sat, sat)
                nxt = [A @ x + B @ v for A, B in verts]
                i = int(np.argmax([max(y @ P @ y for P in Ps) for y in nxt]))
            counts[i] += 1
            return verts[i]

        run, tr = run_one(
            loop, "switching greedy", a0, start, x0, 0.0, steps=steps, schedule=greedy
        )
        run.max_barrier_level = level(tr.x)
        run.alpha = [float(c) for c in counts / max(counts.sum(), 1.0)]
        out.append(run)
    return out


def sample_trajectories(
    loop: ClosedLoop, count: int, t_final: float, seed: int = 0, steps: int = 200
) -> list[tuple[np.ndarray, Trajectory]]:
    """``count`` trajectories from the boundary of B for the figures: α random on Λ_N (the
    vertex when N = 1), one per trajectory (discrete time: ``steps`` steps of the map).
    Returns (α, trajectory) pairs."""
    rng = np.random.default_rng(seed)
    out: list[tuple[np.ndarray, Trajectory]] = []
    N = loop.problem.N
    draws = rng.dirichlet(np.ones(N), size=count) if N > 1 else np.ones((count, 1))
    for k, a in enumerate(draws):
        x0 = loop.boundary(a, 1, np.random.default_rng([seed, 2, k]))[0]
        _, tr = run_one(loop, "", a, "B", x0, t_final, steps=steps)
        out.append((a, tr))
    return out
