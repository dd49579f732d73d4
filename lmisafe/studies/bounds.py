"""Upper bounds beside a certificate: the smallest h at which a given gain is falsified.

A certificate for the gain K proves that every trajectory of the saturated closed loop

    x' = A(α) x + B(α) sat(K x)      (discrete time: x+ = A(α) x + B(α) sat(K x))

that starts in I(h) stays in S.  One trajectory from ∂I(h) that leaves S is therefore a fact
that no certificate for this K, of any method, can state I(h') ⊆ B with h' >= h (I(h') ⊇
I(h) contains that start).  :func:`gain_bound` searches for the smallest such h:

* **the search**: for each h, trajectories from points on ∂I(h) (a fixed set of directions,
  uniform angles in two dimensions, seeded Gaussian directions above, plus local perturbations
  of the best ones found so far), at every vertex α = e_i and at random α on the simplex Λ_N
  (constant α), and, for a method that claims time-varying α
  (:attr:`lmisafe.methods.Method.alpha_varying`) with N > 1, under a bang-bang switching
  adversary that picks at every decision instant the vertex that raises the safe level most
  over the next step.  These are integrated together by a fixed-step Runge-Kutta (RK4) scheme
  on the batch, a search device only: it proposes, it proves nothing;
* **the witness**: the trajectory with the highest peak of x'Sx/s (:func:`~lmisafe.studies.
  simulate.safety_levels`) is replayed by the mode-by-mode integrator of
  :mod:`lmisafe.studies.trajectories` at two tolerances (:data:`TOLERANCES`), and the probe
  counts as falsified only if both leave S (beyond :data:`~lmisafe.studies.simulate.SAFE_TOL`);
  a discrete-time witness is the exact float64 iteration of the map;
* **the bisection** on h (:func:`lmisafe.studies.bisection.find_boundary`, ends probed) over
  (0, h_S], h_S the largest h with ∂I(h) inside S on the sampled directions (beyond it the
  start itself is outside S): falsification is monotone in h (I(h) grows with h), so the
  bracket's infeasible end is the smallest falsified h found, ``h_upper``, with its witness.

``h_upper`` is an upper bound on what any certificate for this K can reach; it is not the
smallest falsifying h (a better search may find a smaller one).  Its witness is a JSON
document (:meth:`Witness.to_dict`) that ``lmisafe simulate --witness`` replays (:func:`replay`).

References
----------
Lacerda & Silva, the closed loop (1)-(5) and the sets (10)-(11); the falsification view of
Kapinski et al., "Simulation-based approaches for verification of embedded control systems",
IEEE Control Systems Magazine 36(6), 2016.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lmisafe.errors import InputError
from lmisafe.model.composite import CompositeFeedback
from lmisafe.model.problem import Problem
from lmisafe.status import Status
from lmisafe.studies.bisection import find_boundary
from lmisafe.studies.simulate import SAFE_TOL, safety_levels
from lmisafe.studies.trajectories import LAW_ATOL, LAW_RTOL, integrate, iterate

__all__ = [
    "TOLERANCES",
    "GainBound",
    "Replay",
    "Witness",
    "gain_bound",
    "replay",
    "witness_from_dict",
]

#: A gain: a matrix K, or Hu & Lin's composite law (``hull-composite``,
#: :mod:`lmisafe.model.composite`), which the search evaluates in batches and the replays as
#: a controller would.
Gain = np.ndarray | CompositeFeedback

#: The two (rtol, atol) at which a continuous-time witness is replayed; both must leave S.
TOLERANCES: tuple[tuple[float, float], ...] = ((1e-10, 1e-12), (1e-7, 1e-9))
#: Bisection on h: relative width of the final bracket.
REL_TOL = 1e-4
#: Random constant α drawn on Λ_N (N > 1) besides the vertices.
RANDOM_ALPHAS = 4
#: A trajectory's RK4 peak must exceed 1 by this before it is replayed.
SEARCH_MARGIN = 1e-9
#: The search stops integrating a trajectory once its level reaches this (it left S).
ESCAPE = 4.0
#: Local perturbations of each of the best directions per probe, and how many are kept.
LOCAL = 48
FOCUS = 3
#: The switching adversary's dwell time (continuous time): it decides this often.
DWELL = 0.05
#: The RK4 search step times the largest closed-loop rate, and the largest step.
STEP_RATE = 0.5
MAX_STEP = 0.02
#: A search trajectory below this fraction of its start level has converged (it stops).
SETTLED = 1e-3
#: Steps of the discrete-time search per run, by default.
DT_STEPS = 2000


# --------------------------------------------------------------------------- witness


@dataclass
class Witness:
    """One trajectory from ∂I(h) that leaves S (replayed at :data:`TOLERANCES`).

    Attributes
    ----------
    h : float
        The level of the initial set, x0 ∈ ∂I(h).
    x0 : list of float
    alpha : list of float or None
        The constant α of the run (``None`` for a switching run).
    switching : list of [t, α] or None
        A switching schedule: α is the given vertex from time t (step k in discrete time)
        until the next entry.
    t_exit : float
        The first time x'Sx/s > 1 (the tightest tolerance's replay).
    K : ndarray
    problem : dict
        The problem (:meth:`lmisafe.model.problem.Problem.to_dict`) with ``initial.h = h``.
    peaks : list of dict
        Per replay: ``rtol``, ``atol`` (``null`` in discrete time: exact iteration), the
        largest safe level reached and the exit time.
    """

    h: float
    x0: list[float]
    alpha: list[float] | None
    switching: list[list[Any]] | None
    t_exit: float
    K: Gain
    problem: dict[str, Any]
    peaks: list[dict[str, Any]] = field(default_factory=list)
    t_final: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"kind": "witness", "h": self.h, "x0": self.x0}
        if self.switching is not None:
            d["switching"] = self.switching
        else:
            d["alpha"] = self.alpha
        d |= {
            "t_exit": self.t_exit,
            "t_final": self.t_final,
            "controller": _controller_dict(self.K),
            "replays": self.peaks,
            "problem": self.problem,
        }
        return d


def _require(ok: bool, source: str, path: str, expected: str, found: Any) -> None:
    if not ok:
        raise InputError("", source=source, field=path, expected=expected, found=repr(found))


def _vector(raw: Any, n: int, source: str, path: str) -> np.ndarray:
    ok = isinstance(raw, list) and len(raw) == n
    _require(ok, source, path, f"a list of {n} numbers", raw)
    try:
        v = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        v = np.full(n, np.nan)
    _require(bool(np.all(np.isfinite(v))), source, path, "finite numbers", raw)
    return v


def witness_from_dict(doc: Mapping[str, Any], source: str = "<witness>") -> tuple[Problem, Witness]:
    """Read a witness document (:meth:`Witness.to_dict`) back, with its problem.

    Raises
    ------
    InputError
        A missing or malformed field (exit 2), named with the file.
    """
    from lmisafe.methods.loading import problem_from_dict

    _require(isinstance(doc, Mapping), source, "", "a JSON object", type(doc).__name__)
    _require(doc.get("kind") == "witness", source, "kind", "'witness'", doc.get("kind"))
    raw: Any = doc.get("problem")
    _require(isinstance(raw, Mapping), source, "problem", "a problem mapping", raw)
    prob = problem_from_dict(dict(raw), source=f"{source}: problem")
    n, nu, N = prob.n_x, prob.n_u, prob.N
    h: Any = doc.get("h")
    _require(
        isinstance(h, int | float) and not isinstance(h, bool) and math.isfinite(h) and h > 0,
        source,
        "h",
        "a number > 0",
        h,
    )
    x0 = _vector(doc.get("x0"), n, source, "x0")
    ctl: Any = doc.get("controller")
    K = _controller_from_dict(ctl, n, nu, source)
    alpha = switching = None
    if "switching" in doc:
        sched = doc["switching"]
        _require(
            isinstance(sched, list) and len(sched) > 0,
            source,
            "switching",
            "a non-empty list of [t, alpha]",
            sched,
        )
        switching = []
        last = -math.inf
        for k, entry in enumerate(sched):
            path = f"switching[{k}]"
            _require(isinstance(entry, list) and len(entry) == 2, source, path, "[t, alpha]", entry)
            t = entry[0]
            _require(
                isinstance(t, int | float) and math.isfinite(t) and t > last,
                source,
                path,
                "increasing finite times",
                t,
            )
            a = _vector(entry[1], N, source, path + "[1]")
            switching.append([float(t), a.tolist()])
            last = t
    else:
        alpha = _vector(doc.get("alpha"), N, source, "alpha").tolist()
    t_final = doc.get("t_final", 20.0)
    _require(
        isinstance(t_final, int | float) and math.isfinite(t_final) and t_final > 0,
        source,
        "t_final",
        "a number > 0",
        t_final,
    )
    t_exit = doc.get("t_exit", 0.0)
    w = Witness(
        h=float(h),
        x0=x0.tolist(),
        alpha=alpha,
        switching=switching,
        t_exit=float(t_exit) if isinstance(t_exit, int | float) else 0.0,
        K=K,
        problem=dict(raw),
        t_final=float(t_final),
    )
    return prob, w


def _controller_dict(K: Gain) -> dict[str, Any]:
    """A witness's ``controller``: ``{"K"}``, or a composite law's F_pieces and W_pieces."""
    if isinstance(K, CompositeFeedback):
        return K.to_dict()
    return {"K": K.tolist()}


def _matrix_rows(raw: Any, rows: int, n: int, source: str, path: str) -> np.ndarray:
    _require(isinstance(raw, list) and len(raw) == rows, source, path, f"{rows} rows", raw)
    return np.vstack([_vector(r, n, source, f"{path}[{j}]") for j, r in enumerate(raw)])


def _controller_from_dict(ctl: Any, n: int, nu: int, source: str) -> Gain:
    """:func:`_controller_dict` read back (InputError naming the field otherwise)."""
    ok = isinstance(ctl, Mapping) and ("K" in ctl or "F_pieces" in ctl)
    _require(ok, source, "controller.K", "a gain (or controller.F_pieces)", ctl)
    if "K" in ctl:
        return _matrix_rows(ctl["K"], nu, n, source, "controller.K")
    Fs, Ws = ctl["F_pieces"], ctl.get("W_pieces")
    _require(isinstance(Fs, list) and len(Fs) > 0, source, "controller.F_pieces", "gains", Fs)
    ok = isinstance(Ws, list) and len(Ws) == len(Fs)
    _require(ok, source, "controller.W_pieces", f"{len(Fs)} pieces", Ws)
    F = [_matrix_rows(f, nu, n, source, f"controller.F_pieces[{k}]") for k, f in enumerate(Fs)]
    W = [_matrix_rows(w, n, n, source, f"controller.W_pieces[{k}]") for k, w in enumerate(Ws)]
    for k, Wk in enumerate(W):
        ok = bool(np.allclose(Wk, Wk.T)) and bool(np.all(np.linalg.eigvalsh(Wk + Wk.T) > 0))
        _require(ok, source, f"controller.W_pieces[{k}]", "a positive definite matrix", Wk)
    return CompositeFeedback.of(W, F)


# --------------------------------------------------------------------------- replay


@dataclass
class Replay:
    """One replay of a witness: the samples, the largest safe level and the exit time."""

    t: np.ndarray
    x: np.ndarray
    max_level: float
    t_exit: float | None
    rtol: float | None
    atol: float | None

    @property
    def leaves(self) -> bool:
        return self.max_level > 1.0 + SAFE_TOL

    def to_dict(self) -> dict[str, Any]:
        return {
            "rtol": self.rtol,
            "atol": self.atol,
            "max_safe_level": self.max_level,
            "t_exit": self.t_exit,
            "leaves_safe_set": self.leaves,
        }


def _system(prob: Problem, alpha: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    A = sum(a * Ai for a, Ai in zip(alpha, prob.A, strict=True))
    B = sum(a * Bi for a, Bi in zip(alpha, prob.B, strict=True))
    return np.asarray(A, dtype=float), np.asarray(B, dtype=float)


def replay(
    prob: Problem,
    K: Gain,
    x0: Sequence[float],
    *,
    alpha: Sequence[float] | None = None,
    switching: Sequence[Sequence[Any]] | None = None,
    t_final: float = 20.0,
    rtol: float = TOLERANCES[0][0],
    atol: float = TOLERANCES[0][1],
) -> Replay:
    """Integrate one run (constant ``alpha`` or a ``switching`` schedule) by the mode-by-mode
    integrator (:func:`lmisafe.studies.trajectories.integrate`, interval by interval of the
    schedule), or iterate it exactly in discrete time (``t_final`` steps)."""
    if prob.time.sampled:
        raise InputError(
            "",
            source=prob.source,
            field="time.kind",
            expected="continuous or discrete (a sampled-data witness is not implemented)",
            found="sampled",
        )
    Sn = np.zeros((prob.n_x, prob.n_x))  # x'Sx/s on the plant's states (model.loop)
    Sn[: prob.n_set, : prob.n_set] = prob.S / prob.s
    x = np.asarray(x0, dtype=float)
    pieces: list[tuple[float, Sequence[float]]]
    if switching is not None:
        pieces = [(float(t), a) for t, a in switching]
    else:
        assert alpha is not None
        pieces = [(0.0, alpha)]
    if prob.discrete:
        steps = round(t_final)
        systems = []
        for k in range(steps):
            a = pieces[0][1]
            for t, ak in pieces:
                if t <= k:
                    a = ak
            systems.append(_system(prob, a))
        if not isinstance(K, np.ndarray):  # hull-composite is continuous-time only
            raise InputError(
                "",
                source=prob.source,
                field="time.kind",
                expected="continuous time for a composite law (controller.F_pieces)",
                found="discrete",
            )
        tr = iterate(systems, K, prob.u_max, x, steps, Sn)
        lv = safety_levels(prob, tr.x)
        exit_k = int(np.argmax(lv > 1.0)) if lv.max() > 1.0 else None
        return Replay(tr.t, tr.x, float(lv.max()), exit_k and float(tr.t[exit_k]), None, None)
    ts: list[np.ndarray] = []
    xs: list[np.ndarray] = []
    ends = [t for t, _ in pieces[1:]] + [t_final]
    for (t0, a), t1 in zip(pieces, ends, strict=True):
        t1 = min(t1, t_final)
        if t1 <= t0:
            continue
        A, B = _system(prob, a)
        tr = integrate(A, B, K, prob.u_max, x, t1 - t0, Sn, rtol=rtol, atol=atol)
        ts.append(tr.t + t0)
        xs.append(tr.x)
        x = tr.x[-1]
        if tr.escaped:
            break
    T = np.concatenate(ts)
    X = np.concatenate(xs)
    lv = safety_levels(prob, X)
    t_exit = float(T[int(np.argmax(lv > 1.0))]) if lv.max() > 1.0 else None
    if isinstance(K, CompositeFeedback):  # the tolerances integrate_law actually used
        rtol, atol = max(rtol, LAW_RTOL), max(atol, LAW_ATOL)
    return Replay(T, X, float(lv.max()), t_exit, rtol, atol)


def replays(prob: Problem, K: Gain, w: Witness) -> list[Replay]:
    """The witness replayed at every tolerance of :data:`TOLERANCES` (once in discrete time)."""
    tols = TOLERANCES[:1] if prob.discrete else TOLERANCES
    return [
        replay(
            prob,
            K,
            w.x0,
            alpha=w.alpha,
            switching=w.switching,
            t_final=w.t_final,
            rtol=r,
            atol=a,
        )
        for r, a in tols
    ]


# --------------------------------------------------------------------------- the search


def _unit_boundary(prob: Problem, D: np.ndarray) -> np.ndarray | None:
    """Directions (rows of D, on the plant's n_set states) mapped radially onto ∂I(1), a
    dynamic controller's states at rest (0: :mod:`lmisafe.model.loop`, as ``simulate``
    starts them); ``None`` for a polytope given by its vertices (its boundary points are
    sampled instead, :func:`start_points`)."""
    poly = prob.initial_polytope
    D = D[:, : prob.n_set]
    if poly is None:
        q = np.einsum("ij,jk,ik->i", D, prob.H, D)
        return _pad(prob, D / np.sqrt(q)[:, None])
    if poly.box is not None:
        return _pad(prob, D / np.max(np.abs(D) / poly.box, axis=1)[:, None])
    return None


def _pad(prob: Problem, U: np.ndarray) -> np.ndarray:
    """Points on the plant's states completed with a dynamic controller's at rest."""
    if U.shape[1] == prob.n_x:
        return U
    return np.hstack([U, np.zeros((len(U), prob.n_x - U.shape[1]))])


def _directions(n: int, count: int, rng: np.random.Generator) -> np.ndarray:
    if n == 2:
        th = np.linspace(0.0, 2 * np.pi, count, endpoint=False)
        return np.stack([np.cos(th), np.sin(th)], axis=1)
    if n == 1:
        return np.array([[1.0], [-1.0]])
    return rng.standard_normal((count, n))


def start_points(prob: Problem, count: int, rng: np.random.Generator) -> np.ndarray:
    """Points on ∂I(1) (I(h) = sqrt(h) I(1) for every set kind: the levels scale)."""
    U = _unit_boundary(prob, _directions(prob.n_set, count, rng))
    if U is not None:
        return U
    from lmisafe.studies.simulate import polytope_points

    assert prob.initial_polytope is not None
    return _pad(prob, np.array(polytope_points(prob.initial_polytope, 1.0, count, rng)))


def _matvec(M: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Row-wise M_p y_p (M: P x a x b, y: P x b)."""
    return (M * y[:, None, :]).sum(axis=2)


def _rk4_batch(
    prob: Problem,
    K: Gain,
    As: np.ndarray,
    Bs: np.ndarray,
    X0: np.ndarray,
    dt: float,
    steps: int,
    chooser: Callable[[np.ndarray], np.ndarray] | None = None,
    dwell: int = 1,
) -> tuple[np.ndarray, np.ndarray | None]:
    """The peak safe level of each trajectory p of x' = A_p x + B_p sat(K x) from row p of
    X0 (As: P x n x n, Bs: P x n x n_u), by RK4 with step dt (discrete time: the map); with
    ``chooser``, As and Bs are the N vertices and each trajectory runs the vertex it picks
    from its state every ``dwell`` steps (returned per step, P columns).  A trajectory stops
    at level :data:`ESCAPE` (it left S) or once below :data:`SETTLED` times its start level
    (it converged); the batch is compacted to the running ones as they stop."""
    mu = np.full(prob.n_u, np.inf) if prob.u_max is None else prob.u_max
    P = len(X0)
    live = np.arange(P)
    x = X0.copy()
    if chooser is None:
        A, B = As, Bs
    else:
        A, B = As[np.zeros(P, dtype=int)], Bs[np.zeros(P, dtype=int)]
    start = safety_levels(prob, x)
    peak = start.copy()
    choices = np.zeros((steps, P), dtype=np.int16) if chooser is not None else None
    idx = np.zeros(P, dtype=np.int16)
    law = _BatchLaw(K)

    def f(y: np.ndarray) -> np.ndarray:
        return _matvec(A, y) + _matvec(B, np.clip(law(y), -mu, mu))

    for k in range(steps):
        if chooser is not None:
            if k % dwell == 0:
                idx = chooser(x)
                A, B = As[idx], Bs[idx]
            assert choices is not None
            choices[k, live] = idx
        if prob.discrete:
            x = f(x)
        else:
            k1 = f(x)
            k2 = f(x + 0.5 * dt * k1)
            k3 = f(x + 0.5 * dt * k2)
            k4 = f(x + dt * k3)
            x = x + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        lv = safety_levels(prob, x)
        peak[live] = np.maximum(peak[live], lv)
        stop = (lv >= ESCAPE) | (lv < SETTLED * start[live]) | ~np.isfinite(lv)
        if stop.any():
            keep = ~stop
            live, x, A, B, idx = live[keep], x[keep], A[keep], B[keep], idx[keep]
            law.keep(keep)
            if not len(live):
                break
    return peak, choices


class _BatchLaw:
    """The unsaturated inputs of a batch of states: x K' for a gain; a composite law's by
    :meth:`CompositeFeedback.batch`, warm-started per trajectory from its previous
    evaluation (:meth:`keep` compacts that memory with the batch)."""

    def __init__(self, K: Gain) -> None:
        self.K = K
        self.G: np.ndarray | None = None

    def __call__(self, y: np.ndarray) -> np.ndarray:
        if isinstance(self.K, np.ndarray):
            return y @ self.K.T
        U, G, _gap = self.K.batch(
            y, self.G if self.G is not None and len(self.G) == len(y) else None
        )
        self.G = G
        return U

    def keep(self, rows: np.ndarray) -> None:
        if self.G is not None:
            self.G = self.G[rows]


def _greedy(prob: Problem, K: Gain, dt: float) -> Callable[[np.ndarray], np.ndarray]:
    """The switching adversary: per state, the vertex whose field raises the safe level most
    over one step (an Euler look-ahead: bang-bang in α)."""
    mu = np.full(prob.n_u, np.inf) if prob.u_max is None else prob.u_max
    h = dt if not prob.discrete else 1.0
    law = _BatchLaw(K)

    def choose(x: np.ndarray) -> np.ndarray:
        u = np.clip(law(x), -mu, mu)
        lv = []
        for A, B in zip(prob.A, prob.B, strict=True):
            nxt = x @ A.T + u @ B.T
            lv.append(safety_levels(prob, x + h * nxt if not prob.discrete else nxt))
        return np.argmax(np.vstack(lv), axis=0).astype(np.int16)

    return choose


def _schedule(choice: np.ndarray, dt: float, N: int) -> list[list[Any]]:
    """A per-step vertex choice as [[t, α], ...] at the changes (α a vertex e_i)."""
    out: list[list[Any]] = []
    last = -1
    for k, i in enumerate(choice):
        if i != last:
            a = [0.0] * N
            a[int(i)] = 1.0
            out.append([float(k * dt), a])
            last = int(i)
    return out


def _step_size(prob: Problem, K: Gain) -> float:
    """RK4 step: :data:`STEP_RATE` over the largest closed-loop rate, at most
    :data:`MAX_STEP`.  A composite law's is :func:`_composite_rate` (its pieces' gains can
    be large enough to make the linear rate meaningless: a piece that acts bang-bang)."""
    if isinstance(K, CompositeFeedback):
        rate = _composite_rate(prob, K)
    else:
        rate = max(
            max(float(np.linalg.norm(A, 2)), float(np.linalg.norm(A + B @ K, 2)))
            for A, B in zip(prob.A, prob.B, strict=True)
        )
    return float(min(MAX_STEP, STEP_RATE / max(rate, 1e-12)))


def _composite_rate(prob: Problem, law: CompositeFeedback) -> float:
    """The search's rate for a composite law: the fastest piece's, ||A_i + B_i F_k||, but
    never more than the saturated rate max ||A_i|| + max ||B_i|| ||mu_0|| / r_S (r_S the
    safe set's smallest half-width): a higher-gain piece is saturated except in a slab
    thinner than what that rate resolves, where the RK4 search chatters across it (a
    search device; every witness is replayed by the law's adaptive integrator)."""
    linear = max(law.rate(A, B) for A, B in zip(prob.A, prob.B, strict=True))
    if prob.u_max is None:
        return linear
    n = prob.n_x
    rng = np.random.default_rng(0)
    D = np.vstack([np.eye(n), rng.standard_normal((200, n))])
    D /= np.linalg.norm(D, axis=1)[:, None]
    r_S = float(1.0 / np.sqrt(safety_levels(prob, D).max()))
    saturated = (
        max(float(np.linalg.norm(A, 2)) for A in prob.A)
        + max(float(np.linalg.norm(B, 2)) for B in prob.B) * float(np.linalg.norm(prob.u_max)) / r_S
    )
    return min(linear, saturated)


@dataclass
class GainBound:
    """The bracket for one gain: certified (when a verified certificate says so) and the
    smallest falsified h found, with its witness.

    Attributes
    ----------
    h_certified : float or None
        The certificate's ``initial.h`` when it passed :func:`lmisafe.checking.verify`.
    h_upper : float or None
        The smallest h at which the search found a witness (``None``: none up to h_S).
    witness : Witness or None
    safe_below : float or None
        The largest h probed at which the search found no exit (the bracket's other end).
    h_geometric : float
        h_S: the largest h with ∂I(h) inside S on the sampled start points.
    reasons : dict
        Why a part is ``None``.
    search : dict
        What was searched: start points, α, switching, horizon, step, probes.
    """

    h_certified: float | None
    h_upper: float | None
    witness: Witness | None
    safe_below: float | None
    h_geometric: float
    reasons: dict[str, str] = field(default_factory=dict)
    search: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "h_certified": self.h_certified,
            "h_upper": self.h_upper,
            "witness": self.witness.to_dict() if self.witness is not None else None,
            "safe_below": self.safe_below,
            "h_geometric": self.h_geometric,
            "reasons": dict(self.reasons),
            "search": dict(self.search),
        }


def gain_bound(
    prob: Problem,
    K: Gain,
    *,
    h_certified: float | None = None,
    varying_alpha: bool = False,
    t_final: float = 20.0,
    steps: int = DT_STEPS,
    directions: int | None = None,
    seed: int = 0,
    rel_tol: float = REL_TOL,
) -> GainBound:
    """Search for the smallest h at which a trajectory of the loop with gain K from ∂I(h)
    leaves S (module docstring).

    Parameters
    ----------
    prob : Problem
        The plant, I, S and mu_0 (its ``initial.h`` is not read: h is searched).
    K : ndarray or CompositeFeedback
        The gain (n_u x n_x), or a composite law (``hull-composite``).
    h_certified : float, optional
        A verified certificate's h, reported beside the bound (not used by the search).
    varying_alpha : bool
        Also attack with the switching adversary (a method that claims time-varying α).
    t_final : float
        The horizon of every run (continuous time); ``steps`` in discrete time.
    directions : int, optional
        Start points on ∂I per probe (default 180 in two dimensions, 200 above).
    seed : int
        Seed of the start directions and random α.
    rel_tol : float
        Relative width of the final bracket on h.

    Returns
    -------
    GainBound
        ``h_upper`` with a witness replayed at two tolerances, or ``None`` and why.
    """
    if prob.time.sampled:
        raise InputError(
            "",
            source=prob.source,
            field="time.kind",
            expected="continuous or discrete for a gain bound (sampled data: not implemented)",
            found="sampled",
        )
    rng = np.random.default_rng(seed)
    n, N = prob.n_x, prob.N
    count = directions or (180 if prob.n_set == 2 else 200)
    U = start_points(prob, count, rng)
    lv1 = safety_levels(prob, U)
    h_geo = float(1.0 / lv1.max())
    alphas = [np.eye(N)[i] for i in range(N)]
    if N > 1:
        alphas += list(rng.dirichlet(np.ones(N), size=RANDOM_ALPHAS))
    dt = 1.0 if prob.discrete else _step_size(prob, K)
    nsteps = steps if prob.discrete else math.ceil(t_final / dt)
    horizon = float(steps) if prob.discrete else float(t_final)
    switching = varying_alpha and N > 1
    verts_A, verts_B = np.stack(prob.A), np.stack(prob.B)
    alpha_A = np.stack([_system(prob, a)[0] for a in alphas])
    alpha_B = np.stack([_system(prob, a)[1] for a in alphas])
    # the adversary decides every DWELL time units (every step in discrete time)
    dwell = 1 if prob.discrete else max(1, round(DWELL / dt))
    witnesses: dict[float, Witness] = {}
    focus: list[np.ndarray] = []  # the best unit start points so far (local refinement)
    local_rng = np.random.default_rng([seed, 1])
    scale = [0.05]
    probes = [0]

    def candidates() -> np.ndarray:
        if not focus or _unit_boundary(prob, U[:1]) is None:
            return U
        extra = []
        for u in focus:
            D = u[None, :] + scale[0] * local_rng.standard_normal((LOCAL, n)) * np.linalg.norm(u)
            mapped = _unit_boundary(prob, D)
            assert mapped is not None
            extra.append(mapped)
        return np.vstack([U, *extra])

    def probe(h: float) -> Status:
        probes[0] += 1
        P = candidates()
        X0 = math.sqrt(h) * P
        runs: list[tuple[float, int, Any]] = []  # (peak, start index, alpha or schedule)
        M, G = len(X0), len(alphas)
        peak, _ = _rk4_batch(
            prob,
            K,
            np.repeat(alpha_A, M, axis=0),
            np.repeat(alpha_B, M, axis=0),
            np.tile(X0, (G, 1)),
            dt,
            nsteps,
        )
        for g, a in enumerate(alphas):
            runs += [(float(peak[g * M + i]), i, a) for i in range(M)]
        if switching:
            peak, choices = _rk4_batch(
                prob, K, verts_A, verts_B, X0, dt, nsteps, _greedy(prob, K, dt), dwell
            )
            assert choices is not None
            runs += [(float(peak[i]), i, ("switching", choices[:, i])) for i in range(M)]
        runs.sort(key=lambda r: -r[0])
        seen: list[int] = []
        for _pk, i, _ in runs:
            if i not in seen and len(seen) < FOCUS:
                seen.append(i)
        focus[:] = [P[i] for i in seen]
        scale[0] = max(scale[0] * 0.7, 1e-4)
        best_const = next((r for r in runs if not isinstance(r[2], tuple)), None)
        best_switch = next((r for r in runs if isinstance(r[2], tuple)), None)
        tries = sorted((r for r in (best_const, best_switch) if r is not None), key=lambda r: -r[0])
        for pk, i, a in tries:  # the best run of each kind is replayed
            if pk <= 1.0 + SEARCH_MARGIN:
                break
            w = Witness(
                h=h,
                x0=X0[i].tolist(),
                alpha=None if isinstance(a, tuple) else [float(v) for v in a],
                switching=_schedule(a[1], dt, N) if isinstance(a, tuple) else None,
                t_exit=0.0,
                K=K,
                problem=_problem_at(prob, h),
                t_final=horizon,
            )
            reps = replays(prob, K, w)
            if all(r.leaves for r in reps):
                w.peaks = [r.to_dict() for r in reps]
                w.t_exit = float(reps[0].t_exit or 0.0)
                witnesses[h] = w
                return Status.INFEASIBLE
        return Status.FEASIBLE

    lo = h_geo * 1e-6
    brk = find_boundary(probe, lo, h_geo, side="below", probe_ends=True, rel_tol=rel_tol)
    reasons: dict[str, str] = {}
    h_up = brk.infeasible
    witness = witnesses.get(h_up) if h_up is not None else None
    if h_up is None:
        reasons["h_upper"] = (
            f"no trajectory from ∂I(h) found leaving S for h up to h_S = {h_geo:.6g} (the "
            "largest h with I inside S: the geometric limit of any certificate)"
        )
    search = {
        "start_points": len(U),
        "local_refinement": f"{FOCUS} best start points x {LOCAL} perturbations per probe",
        "alpha": "vertex" if N == 1 else f"{N} vertices + {RANDOM_ALPHAS} random on the simplex",
        "switching": "greedy bang-bang adversary" if switching else None,
        "horizon": horizon,
        "time": "discrete (steps)" if prob.discrete else f"RK4 search step {dt:.3g}",
        "replay_tolerances": [list(t) for t in TOLERANCES] if not prob.discrete else "exact",
        "probes": probes[0],
        "bisection": str(brk.stop),
        "rel_tol": rel_tol,
    }
    return GainBound(
        h_certified=h_certified,
        h_upper=h_up,
        witness=witness,
        safe_below=brk.feasible,
        h_geometric=h_geo,
        reasons=reasons,
        search=search,
    )


def _problem_at(prob: Problem, h: float) -> dict[str, Any]:
    d = prob.to_dict()
    d["initial"] = {**d["initial"], "h": h}
    return d


# --------------------------------------------------------------------------- sources


@dataclass
class GainSource:
    """Where a gain comes from: a certificate's ``controller.K`` (its h certified when it
    verifies) or a problem's given ``controller.K``."""

    problem: Problem
    K: Gain | None
    h_certified: float | None
    varying_alpha: bool
    reasons: dict[str, str] = field(default_factory=dict)


def gain_from_certificate(cert: Any) -> GainSource:
    """The gain of a certificate (:class:`~lmisafe.checking.certificate.Certificate`), its
    problem, and its h when :func:`~lmisafe.checking.verify.verify_certificate` passes it
    (float, exact where float rounding leaves it open); whether its method claims
    time-varying α (:attr:`lmisafe.methods.Method.alpha_varying`)."""
    from lmisafe.checking.verify import verify_certificate
    from lmisafe.methods import get_method
    from lmisafe.studies.trajectories import closed_loop_from_certificate

    if cert.kind == "infeasibility":
        raise InputError(
            "",
            source=cert.source,
            field="kind",
            expected="a barrier certificate (an infeasibility certificate has no gain)",
            found="infeasibility",
        )
    loop = closed_loop_from_certificate(cert)
    report = verify_certificate(cert)
    reasons: dict[str, str] = {}
    h_cert: float | None = None
    if report.valid:
        h_cert = float(loop.problem.h)
    else:
        reasons["h_certified"] = f"the certificate does not verify: {report.message}"
    varying = get_method(loop.method, cert.source).alpha_varying
    return GainSource(loop.problem, loop.controller, h_cert, varying, reasons)


def gain_from_problem(prob: Problem) -> GainSource:
    """A problem's given gain (``controller.K``), or none (the problem designs one)."""
    from lmisafe.methods import get_method

    reasons: dict[str, str] = {
        "h_certified": "a problem file, not a certificate (lmisafe design FILE -o CERT; "
        "lmisafe bound CERT)"
    }
    if prob.K is None:
        reasons["gain"] = (
            "the problem designs its gain (no controller.K): bound a certificate of it "
            "(lmisafe design FILE -o CERT; lmisafe bound CERT)"
        )
    varying = get_method(prob.method, prob.source).alpha_varying
    return GainSource(prob, prob.K, None, varying, reasons)


def bound_document(
    gain: GainBound | None,
    any_controller: dict[str, Any] | None,
    reasons: Mapping[str, str],
) -> dict[str, Any]:
    """The ``bound --json`` document: ``gain`` (``h_certified``, ``h_upper``, ``witness``,
    and the search) and ``any_controller``; a part not asked for or not computable is
    ``null`` with its reason in ``reasons``."""
    out_reasons = dict(reasons)
    g: dict[str, Any] | None = None
    if gain is not None:
        g = gain.to_dict()
        out_reasons |= {f"gain.{k}": v for k, v in g.pop("reasons").items()}
    return {"gain": g, "any_controller": any_controller, "reasons": out_reasons}
