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

Non-smooth right-hand side.  sat(Kx) makes the vector field only piecewise affine (Lipschitz, so
solutions are unique) with switching surfaces K_(j) x = ±mu_0(j).  A Runge-Kutta step that
straddles a kink has an invalid error estimate, so the integration is split into *modes*: the
saturation pattern m_j in {-1, 0, +1} is frozen, which makes the field affine and analytic,
x' = (A + B diag(m = 0) K) x + B (m mu_0), and ``solve_ivp`` (DOP853, rtol 1e-10, atol 1e-12)
integrates it with terminal events at the surfaces through which the trajectory *leaves* the
mode's region (directional events, so the restart point on a surface does not re-fire).  At an
event the pattern of the crossed component switches to the region being entered and the
integration restarts from the event state.  Every step is therefore taken on a smooth field,
and the frozen field agrees with the true one on the mode's closed region, so the computed
solution is the true one up to the integrator's tolerance.  A double crossing within one step
(a graze: no sign change at the step ends) is caught when the dense grid samples it (the segment
is then cut at the bisected crossing); one that falls between grid points is shallower than the
curvature over one grid interval, and since sat is 1-Lipschitz its effect on x is bounded by
||B|| x depth x duration of the excursion, negligible at these tolerances.  A tangential touch can
make a restart fire again immediately; after a few zero-length segments the run takes one short
step on the true field with a small ``max_step`` and counts it in ``tangent_steps``.

Levels are evaluated on the dense output of every segment (its steps plus a uniform grid), and a
non-terminal event records the first crossing x'Sx/s = 1.  A run stops early when x'Sx/s reaches
``escape_level`` (default 100): it has left S for good.

References
----------
M. J. Lacerda and F. A. Silva, "Safe control design for uncertain linear systems under input
saturation using Lyapunov barrier functions", eqs. (1)-(5), (10)-(12), Theorems 3 and 4.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lmisafe.checking.certificate import Certificate, matrix
from lmisafe.errors import InputError, SolverFailure
from lmisafe.model.problem import Problem
from lmisafe.model.sets import boundary_points
from lmisafe.status import Status

__all__ = [
    "ALPHA_MODES",
    "ClosedLoop",
    "Run",
    "SimulationReport",
    "Trajectory",
    "closed_loop_from_certificate",
    "integrate",
    "simulate",
]

ALPHA_MODES = ("vertices", "random", "both")
RTOL = 1e-10
ATOL = 1e-12
#: A run violates safety when max x'Sx/s exceeds 1 by more than this (integration tolerance).
SAFE_TOL = 1e-6
MAX_SEGMENTS = 20000


# --------------------------------------------------------------------------- the closed loop


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """What a certificate says about the closed loop, read by keys (no verification).

    Attributes
    ----------
    problem : Problem
        The embedded problem (vertices, I, S, mu_0).
    K : ndarray
        The gain of (5) (``controller.K``, else the problem's given K).
    p : float
        Barrier level of (12).
    P : ndarray or None
        A common barrier matrix (Theorem 4, Corollary 5: ``barrier.P``).
    P_vertices : tuple of ndarray or None
        Theorem 3: the vertex matrices P_i of P(α) = Σ α_i P_i (``barrier.P_vertices``).
    V : ndarray or None
        Theorem 3: the OP1 (21) matrix, E(V, p) ⊆ ∩_i E(P_i, p) (``barrier.V``).
    G : ndarray or None
        The sector multiplier of Lemma 1 (``multipliers.G``); D_u of (8) uses K - G.
    method, objective : str
    """

    problem: Problem
    K: np.ndarray
    p: float
    P: np.ndarray | None = None
    P_vertices: tuple[np.ndarray, ...] | None = None
    V: np.ndarray | None = None
    G: np.ndarray | None = None
    method: str = ""
    objective: str = ""

    def vertex_alpha(self, i: int) -> np.ndarray:
        a = np.zeros(self.problem.N)
        a[i] = 1.0
        return a

    def system(self, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A(α), B(α) of (1)."""
        A = sum(a * Ai for a, Ai in zip(alpha, self.problem.A, strict=True))
        B = sum(a * Bi for a, Bi in zip(alpha, self.problem.B, strict=True))
        return np.asarray(A, dtype=float), np.asarray(B, dtype=float)

    def barrier_matrix(self, alpha: np.ndarray) -> np.ndarray:
        """P(α): the common P, or Σ α_i P_i for a Theorem 3 certificate."""
        if self.P is not None:
            return self.P
        assert self.P_vertices is not None
        return np.asarray(
            sum(a * Pi for a, Pi in zip(alpha, self.P_vertices, strict=True)), dtype=float
        )


def _spd(M: np.ndarray, source: str, path: str) -> np.ndarray:
    M = (M + M.T) / 2
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        raise InputError(
            "",
            source=source,
            field=path,
            expected="a positive definite matrix (an ellipsoid to start from)",
            found="a matrix that is not positive definite",
        ) from None
    return M


def closed_loop_from_certificate(
    cert: Mapping[str, Any] | Certificate, source: str = "<certificate>"
) -> ClosedLoop:
    """Read the closed loop and its barrier from a certificate mapping, without verifying it.

    Supports ``barrier.P`` (Theorem 4, Corollary 5) and ``barrier.P_vertices`` with the
    optional ``barrier.V`` (Theorem 3).

    Raises
    ------
    InputError
        Missing keys, wrong shapes, non-finite numbers, or a barrier matrix that is not
        positive definite (exit 2).
    """
    c = cert if isinstance(cert, Certificate) else Certificate(dict(cert), source)
    source = c.source
    prob = c.embedded_problem()
    n, nu = prob.n_x, prob.n_u
    ctl = c.section("controller")
    if "K" in ctl:
        K = c.matrix("controller.K", (nu, n))
    elif prob.K is not None:
        K = prob.K
    else:
        raise InputError(
            "", source=source, field="controller.K", expected=f"a gain ({nu}, {n})", found="none"
        )
    bar = c.section("barrier")
    p = c.number("barrier.p")
    if p <= 0:
        raise InputError("", source=source, field="barrier.p", expected="p > 0", found=f"{p:g}")
    P = Pv = V = None
    if "P" in bar:
        P = _spd(c.matrix("barrier.P", (n, n)), source, "barrier.P")
    elif "P_vertices" in bar:
        raw_pv = bar["P_vertices"]
        if not isinstance(raw_pv, list) or len(raw_pv) != prob.N:
            raise InputError(
                "",
                source=source,
                field="barrier.P_vertices",
                expected=f"a list of {prob.N} matrices (one per vertex)",
                found=type(raw_pv).__name__
                + (f" of length {len(raw_pv)}" if isinstance(raw_pv, list) else ""),
            )
        Pv = tuple(
            _spd(matrix(m, (n, n), source, f"barrier.P_vertices[{i}]"), source, "barrier.P")
            for i, m in enumerate(raw_pv)
        )
        if "V" in bar:
            V = _spd(c.matrix("barrier.V", (n, n)), source, "barrier.V")
    else:
        raise InputError(
            "",
            source=source,
            field="barrier",
            expected="barrier.P or barrier.P_vertices",
            found="neither",
        )
    G = None
    if "G" in c.section("multipliers"):
        G = c.matrix("multipliers.G", (nu, n))
    return ClosedLoop(
        problem=prob,
        K=K,
        p=p,
        P=P,
        P_vertices=Pv,
        V=V,
        G=G,
        method=str(c.document.get("method", "")),
        objective=c.objective,
    )


# --------------------------------------------------------------------------- one trajectory


@dataclass
class Trajectory:
    """One integrated trajectory: times, states (len(t) x n_x) and run statistics."""

    t: np.ndarray
    x: np.ndarray
    saturated_time: float
    exit_time: float | None
    escaped: bool
    segments: int
    tangent_steps: int


def _mode_of(z: np.ndarray, mu: np.ndarray) -> np.ndarray:
    return np.where(z > mu, 1, np.where(z < -mu, -1, 0))


def _frozen_field(
    A: np.ndarray, B: np.ndarray, K: np.ndarray, mu: np.ndarray, mode: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """x' = F x + c with the saturation pattern ``mode`` frozen."""
    lin = (mode == 0).astype(float)
    F = A + B @ (lin[:, None] * K)
    c = B @ (mode * np.where(mode != 0, mu, 0.0))
    return F, c


def _events(
    K: np.ndarray, mu: np.ndarray, mode: np.ndarray, Sn: np.ndarray, escape: float
) -> tuple[list[Callable[..., float]], list[tuple[int, int] | None]]:
    """Terminal leaving-events of the mode's region (with the pattern entered), the escape
    event (terminal) and the crossing of the safe level 1 (not terminal)."""
    evs: list[Callable[..., float]] = []
    targets: list[tuple[int, int] | None] = []

    def make(j: int, offset: float, direction: int) -> Callable[..., float]:
        def g(_t: float, x: np.ndarray) -> float:
            return float(K[j] @ x - offset)

        g.terminal = True  # type: ignore[attr-defined]
        g.direction = direction  # type: ignore[attr-defined]
        return g

    for j, m in enumerate(mode):
        if not np.isfinite(mu[j]):  # no saturation on this input: no switching surface
            continue
        if m == 0:
            evs += [make(j, mu[j], +1), make(j, -mu[j], -1)]
            targets += [(j, 1), (j, -1)]
        elif m == 1:
            evs.append(make(j, mu[j], -1))
            targets.append((j, 0))
        else:
            evs.append(make(j, -mu[j], +1))
            targets.append((j, 0))

    def esc(_t: float, x: np.ndarray) -> float:
        return float(x @ Sn @ x - escape)

    esc.terminal = True  # type: ignore[attr-defined]
    esc.direction = 1  # type: ignore[attr-defined]

    def cross(_t: float, x: np.ndarray) -> float:
        return float(x @ Sn @ x - 1.0)

    cross.terminal = False  # type: ignore[attr-defined]
    cross.direction = 1  # type: ignore[attr-defined]
    return [*evs, esc, cross], [*targets, None, None]


def _first_excursion(
    dense: Callable[[float], np.ndarray],
    tt: np.ndarray,
    X: np.ndarray,
    K: np.ndarray,
    mu: np.ndarray,
    mode: np.ndarray,
) -> tuple[float, tuple[int, int]] | None:
    """The first time the sampled trajectory leaves the frozen mode's region (beyond a
    relative 1e-9), located by bisection on the dense output, and the pattern it enters."""
    from scipy.optimize import brentq

    Z = X @ K.T
    tol = 1e-9 * np.maximum(np.where(np.isfinite(mu), mu, 1.0), 1.0)
    best: tuple[float, tuple[int, int]] | None = None
    for j, m in enumerate(mode):
        if not np.isfinite(mu[j]):
            continue
        z = Z[:, j]
        sides: list[tuple[np.ndarray, float, int]] = []
        if m == 0:
            sides = [(z - mu[j], mu[j], 1), (-mu[j] - z, -mu[j], -1)]
        else:
            sides = [(m * (m * mu[j] - z), m * mu[j], 0)]
        for g, level, enter in sides:
            bad = np.nonzero(g > tol[j])[0]
            if not len(bad) or bad[0] == 0:
                continue
            k = int(bad[0])
            a, b = float(tt[k - 1]), float(tt[k])
            fa = float(K[j] @ dense(a) - level)
            fb = float(K[j] @ dense(b) - level)
            if fa * fb < 0:
                t_root = float(
                    brentq(lambda tau, c=K[j], lv=level: float(c @ dense(tau) - lv), a, b)
                )
            else:
                t_root = a
            if best is None or t_root < best[0]:
                best = (t_root, (j, enter))
    return best


def integrate(
    A: np.ndarray,
    B: np.ndarray,
    K: np.ndarray,
    u_max: np.ndarray | None,
    x0: np.ndarray,
    t_final: float,
    Sn: np.ndarray,
    *,
    escape_level: float = 100.0,
    rtol: float = RTOL,
    atol: float = ATOL,
) -> Trajectory:
    """Integrate x' = A x + B sat(K x) from x0 over [0, t_final], mode by mode.

    Parameters
    ----------
    A, B, K : ndarray
        The system at one α and the gain.
    u_max : ndarray or None
        mu_0(j); ``None`` means no saturation (x' = (A + B K) x).
    Sn : ndarray
        S / s: the safe set is {x'Sn x <= 1}; used for the escape and crossing events.

    Returns
    -------
    Trajectory
        Dense samples of every segment, the saturated time and the first exit time from S.
    """
    from scipy.integrate import solve_ivp

    nu = K.shape[0]
    mu = np.full(nu, np.inf) if u_max is None else np.asarray(u_max, dtype=float)
    x = np.asarray(x0, dtype=float).copy()
    t = 0.0
    mode = _mode_of(K @ x, mu)
    ts: list[np.ndarray] = [np.array([0.0])]
    xs: list[np.ndarray] = [x[None, :]]
    sat_time = 0.0
    exit_time: float | None = 0.0 if x @ Sn @ x > 1.0 else None
    escaped = False
    segments = 0
    tangent = 0
    idle = 0
    tiny = 1e-12 * max(1.0, t_final)
    while t < t_final and not escaped:
        segments += 1
        if segments > MAX_SEGMENTS:
            raise SolverFailure(
                f"more than {MAX_SEGMENTS} saturation switches in one run (from x0 = "
                f"{np.array2string(np.asarray(x0), precision=6)}); the trajectory chatters"
            )
        if idle > 4:  # tangential touches: one short step on the true (kinked) field
            tangent += 1
            idle = 0
            dt = min(1e-6 * max(1.0, t_final), t_final - t)

            def true_field(_t: float, y: np.ndarray) -> np.ndarray:
                u = K @ y
                return A @ y + B @ np.clip(u, -mu, mu)

            sol = solve_ivp(
                true_field, (t, t + dt), x, method="DOP853", rtol=rtol, atol=atol, max_step=dt / 8
            )
            if not sol.success:
                raise SolverFailure(f"integration failed: {sol.message}")
            x = sol.y[:, -1]
            if mode.any():
                sat_time += dt
            t = t + dt
            ts.append(sol.t[1:])
            xs.append(sol.y[:, 1:].T)
            mode = _mode_of(K @ x, mu)
            continue
        F, c = _frozen_field(A, B, K, mu, mode)
        evs, targets = _events(K, mu, mode, Sn, escape_level)
        sol = solve_ivp(
            lambda _t, y, F=F, c=c: F @ y + c,
            (t, t_final),
            x,
            method="DOP853",
            rtol=rtol,
            atol=atol,
            events=evs,
            dense_output=True,
        )
        if sol.status < 0:
            raise SolverFailure(f"integration failed: {sol.message}")
        t_end = float(sol.t[-1])
        grid = np.linspace(t, t_end, max(8, 4 * len(sol.t)))
        tt = np.unique(np.concatenate([sol.t, grid]))
        X = sol.sol(tt).T if len(tt) > 1 else x[None, :]
        # A double crossing inside one step has no sign change at the step ends, so the
        # directional events miss it; the dense grid catches any excursion it samples.
        graze = _first_excursion(sol.sol, tt, X, K, mu, mode)
        switched: list[tuple[int, int]] = []
        if graze is not None:
            t_end, switched = graze[0], [graze[1]]
            keep = tt < t_end
            tt = np.append(tt[keep], t_end)
            X = np.vstack([X[keep], sol.sol(t_end)[None, :]])
        ts.append(tt[1:])
        xs.append(X[1:])
        cross_t = [tc for tc in sol.t_events[-1] if tc <= t_end]
        if exit_time is None and cross_t:
            exit_time = float(cross_t[0])
        if mode.any():
            sat_time += t_end - t
        idle = idle + 1 if t_end - t <= tiny else 0
        x = X[-1].copy()
        t = t_end
        if graze is None and sol.status == 1:  # a terminal event
            if len(sol.t_events[-2]):
                escaped = True
                break
            switched = [
                tgt
                for k, tgt in enumerate(targets)
                if tgt is not None and len(sol.t_events[k]) and sol.t_events[k][-1] >= t_end - tiny
            ]
        if switched:
            z = K @ x
            on = np.abs(np.abs(z) - mu) <= 1e-9 * np.maximum(mu, 1.0)
            new = np.where(on, mode, _mode_of(z, mu))
            for j, m in switched:
                new[j] = m
            mode = new
    return Trajectory(
        t=np.concatenate(ts),
        x=np.concatenate(xs),
        saturated_time=sat_time,
        exit_time=exit_time,
        escaped=escaped,
        segments=segments,
        tangent_steps=tangent,
    )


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
    of I = E(H, h), in the same (seeded) directions for every α."""
    prob = loop.problem
    pts: list[tuple[str, np.ndarray]] = []
    for k, (name, M, m) in enumerate(
        (("B", loop.barrier_matrix(alpha), loop.p), ("I", prob.H, prob.h))
    ):
        rng = np.random.default_rng([seed, k])
        pts += [(name, x) for x in boundary_points(M, m, samples, rng)]
    return pts


def run_one(
    loop: ClosedLoop, label: str, alpha: np.ndarray, start: str, x0: np.ndarray, t_final: float
) -> tuple[Run, Trajectory]:
    """Integrate one trajectory and compute its statistics."""
    prob = loop.problem
    A, B = loop.system(alpha)
    Sn = prob.S / prob.s
    Pn = loop.barrier_matrix(alpha) / loop.p
    tr = integrate(A, B, loop.K, prob.u_max, x0, t_final, Sn)
    safe_lv = np.einsum("ij,jk,ik->i", tr.x, Sn, tr.x)
    bar_lv = np.einsum("ij,jk,ik->i", tr.x, Pn, tr.x)
    t_end = float(tr.t[-1])
    exit_time = tr.exit_time
    if exit_time is None and safe_lv.max() > 1.0:  # a crossing inside one step, seen on the grid
        exit_time = float(tr.t[int(np.argmax(safe_lv > 1.0))])
    run = Run(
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
    return run, tr


#: Documented bounds on a simulation request (checked before any integration).
MAX_SAMPLES = 10_000
MAX_T_FINAL = 1e6


def check_run_options(samples: int, t_final: float, seed: int) -> None:
    """InputError (exit 2) for options outside the documented bounds."""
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
) -> SimulationReport:
    """Simulate the closed loop from ``samples`` points on the boundary of B and of I, for
    every α of ``alpha`` (vertices / random / both).

    Returns
    -------
    SimulationReport
        Per-run statistics and totals; ``return_code`` 1 when a trajectory left S.
    """
    check_run_options(samples, t_final, seed)
    rng = np.random.default_rng(seed)
    rep = SimulationReport(
        problem=loop.problem.name,
        method=loop.method,
        alpha_mode=alpha,
        samples=samples,
        t_final=float(t_final),
        seed=seed,
    )
    for label, a in alphas(loop, alpha, rng):
        for start, x0 in initial_points(loop, a, samples, seed):
            run, _ = run_one(loop, label, a, start, x0, float(t_final))
            rep.runs.append(run)
    return rep


def sample_trajectories(
    loop: ClosedLoop, count: int, t_final: float, seed: int = 0
) -> list[tuple[np.ndarray, Trajectory]]:
    """``count`` trajectories from the boundary of B for the figures: α random on Λ_N (the
    vertex when N = 1), one per trajectory.  Returns (α, trajectory) pairs."""
    rng = np.random.default_rng(seed)
    out: list[tuple[np.ndarray, Trajectory]] = []
    N = loop.problem.N
    draws = rng.dirichlet(np.ones(N), size=count) if N > 1 else np.ones((count, 1))
    for k, a in enumerate(draws):
        P = loop.barrier_matrix(a)
        x0 = boundary_points(P, loop.p, 1, np.random.default_rng([seed, 2, k]))[0]
        _, tr = run_one(loop, "", a, "B", x0, t_final)
        out.append((a, tr))
    return out
