"""The problem: domain model, YAML loader, ``--set`` overrides and all input validation.

A problem file describes an uncertain polytopic continuous-time system (1)/(4) of the paper
(Lacerda & Silva) by its vertices (A_i, B_i), the initial set I = E(H, h) (10), the safe set
S = E(S, s) (11), the actuator limits mu_0(j), an optional given gain K (problem P1), and the
design and solver options.  :func:`load_problem` turns untrusted YAML into an immutable
:class:`Problem` with checked shapes, or raises :class:`~lmisafe.errors.InputError` naming the
file, the field, what was expected and what was found.

This module never imports cvxpy: it is on the start-up path of every command.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from lmisafe.model.disturbance import Disturbance, Performance
from lmisafe.model.loop import Loop
from lmisafe.model.polyhedra import InitialPolytope, SafeFaces

__all__ = [
    "FORMULATIONS",
    "LIMITS",
    "MAGNITUDE",
    "OBJECTIVES",
    "SCHEMA",
    "TIME_KINDS",
    "DesignOptions",
    "Problem",
    "Signal",
    "SolverOptions",
    "TimeModel",
]

#: Documented limits on a problem file (checked before any numerical work).
LIMITS = {
    "file_bytes": 10 * 1024 * 1024,
    "states": 64,
    "inputs": 16,
    "vertices": 4096,
    "nesting": 32,
    "values": 1_000_000,
}

#: Every number's magnitude at most this, and every positive scalar (h, s, mu_0, margin,
#: ...) at least its inverse: squares and inverses of the data (mu_0^2, h H^-1, ...) must
#: stay finite in float64.
MAGNITUDE = 1e100

OBJECTIVES = (
    "max-trace",
    "max-logdet",
    "max-h",
    "max-disturbance",
    "min-l2-gain",
    "feasibility",
)
FORMULATIONS = ("paper", "exact")
SOLVERS = ("clarabel", "ipm", "qics", "scs", "auto")  # auto: lmisafe.solve.choose_solver

# The allowed keys of each section: anything else is a typo and an error.
SCHEMA: dict[str, Any] = {
    "name": None,
    "description": None,
    "states": None,
    "inputs": None,
    "system": {"vertices": None, "A": None, "B": None, "parameters": None},
    "saturation": {"u_max": None},
    "initial": {"H": None, "h": None, "box": None, "vertices": None, "controller": None},
    "safe": {"S": None, "s": None, "box": None, "halfspaces": None},
    "output": {"C": None},
    "controller": {"K": None, "dynamic": {"Ac": None, "Bc": None, "Cc": None, "Dc": None}},
    "anti_windup": {"Ec": None},
    "design": {
        "method": None,
        "objective": None,
        "formulation": None,
        "sigma1": None,
        "margin": None,
        "input_bound": None,
        "y_max": None,
        "pieces": None,
        "gain_digits": None,
    },
    "solver": {"name": None, "fallback": None, "verbose": None, "time_limit": None},
    "time": {"kind": None, "step": None, "degree": None, "grid": None},
    "disturbance": {"E": None, "energy": None, "amplitude": None, "rho": None, "lambda": None},
    "performance": {"Cz": None, "Dz": None},
}
VERTEX_KEYS = ("A", "B", "params")


@dataclass(frozen=True)
class Signal:
    """A state's or an input's name and unit (``states:`` / ``inputs:`` in the problem file).

    Informational: the conditions never read them; reports, tables, plot axes and the
    per-state numbers of JSON and CSV output are labelled with them.
    """

    name: str
    unit: str | None = None

    @property
    def label(self) -> str:
        """``name [unit]`` (``name`` alone without a unit)."""
        return f"{self.name} [{self.unit}]" if self.unit else self.name

    def to_dict(self) -> dict[str, str]:
        return {"name": self.name} | ({"unit": self.unit} if self.unit else {})


def default_signals(prefix: str, count: int) -> tuple[Signal, ...]:
    """``x1 .. xn`` (or ``u1 .. um``): the names of signals a problem file does not name."""
    return tuple(Signal(f"{prefix}{i + 1}") for i in range(count))


@dataclass(frozen=True)
class DesignOptions:
    """What to solve and how strictly.

    Attributes
    ----------
    method : str or None
        ``theorem4``, ``corollary5``, ``theorem3`` or ``theorem4-analysis``; ``None`` picks the
        default from the problem (see :attr:`Problem.method`).
    objective : str
        ``max-trace`` (OP2, eq. 28), ``max-logdet`` (log det W), ``max-h`` (the largest
        certifiable initial level h) or ``feasibility``.
    formulation : str or None
        ``paper`` (the paper's LMIs as printed) or ``exact`` (sigma-free, lossless
        containments, p = 1; see :mod:`lmisafe.methods.containment`); ``None`` (the file
        names none) lets the registry choose: ``exact`` if the method has it, else its only
        one (:meth:`lmisafe.methods.Method.formulation_for`, see :attr:`Problem.formulation`).
    sigma1 : float
        The fixed S-procedure multiplier of (23) and (25) (Remark 2: the paper uses 1).
    sigma1_auto : bool
        ``design.sigma1: auto``: search sigma1 > 0 (paper formulation only), see
        :mod:`lmisafe.search`; ``sigma1`` is then the search's starting point.
    margin : float
        Every strict LMI ``M > 0`` is imposed as ``M >= margin * I`` (recorded in the certificate).
    input_bound : float
        Corollary 5 only: bound on every input over the unit level set, ``|K_(j) x| <= input_bound``
        for ``x`` in E(P, 1), imposed as an LMI of the form (27). Without it max-trace lets the
        gain run away.
    y_max : float
        Theorem 4 only: the bound ``Y <= y_max I`` (equivalently ``T >= I / y_max``) used in the
        retry that lets the solver prove infeasibility; an "infeasible" verdict from that retry
        means "no certificate with T >= I / y_max".
    pieces : int
        ``hull``, ``hull-vertex``, ``hull-composite``: the number J >= 1 of ellipsoids whose
        convex hull is the barrier (:mod:`lmisafe.methods.hull`); every other method
        requires 1.
    gain_digits : int or None
        Round the designed K to this many significant digits and certify the rounded K
        with the method's given-K counterpart (:attr:`lmisafe.methods.Method.analysis`),
        same objective (:func:`lmisafe.studies.design.design_rounded`); ``None``: K as solved.
    """

    method: str | None = None
    objective: str = "max-trace"
    formulation: str | None = None
    sigma1: float = 1.0
    margin: float = 1e-6
    input_bound: float = 10.0
    y_max: float = 1e3
    sigma1_auto: bool = False
    pieces: int = 1
    gain_digits: int | None = None


@dataclass(frozen=True)
class SolverOptions:
    """Which solver first (the other one is the fallback), how chatty, and the time budget
    of one design's solves (``time_limit`` seconds, None: none; every solver is given what
    remains of it, and a plan that exhausts it stops: issue 21's bounded verdicts)."""

    name: str = "auto"
    fallback: bool = True
    verbose: bool = False
    time_limit: float | None = None


#: ``time.kind``: x' = A x + B u (the paper's model), x+ = A x + B u (issue 18), or the
#: continuous plant under a sampled-and-held controller u(t) = sat(K x(kT)) (issue 26).
TIME_KINDS = ("continuous", "discrete", "sampled")


@dataclass(frozen=True)
class TimeModel:
    """The time axis of the model (``time`` in the problem file).

    Attributes
    ----------
    kind : str
        ``continuous`` (default: x' = A(alpha) x + B(alpha) u, the paper's (1)/(7)) or
        ``discrete`` (x(k+1) = A(alpha) x(k) + B(alpha) u(k)) or ``sampled`` (the continuous
        plant x' = A(alpha) x + B(alpha) u with u(t) = sat(K x(kT)) held over
        [kT, (k+1)T), :mod:`lmisafe.model.sampled`); a method applies to one kind
        (:attr:`lmisafe.methods.Method.time`).
    step : float or None
        The sampling period T > 0: informational for a discrete model (what ``lmisafe
        discretize`` used; no condition reads it, optional), the hold period of a sampled
        one (required), refused for a continuous one.
    degree, grid : int or None
        A sampled model's cover of the sampled plant (:mod:`lmisafe.model.sampled`): the
        Taylor degree at the full period and the number of sub-intervals of [0, T] between
        samples; filled by the loader's rule when the file gives none (the certificate
        embeds them; any values give a valid proof, the bounds are recomputed by verify).
    """

    kind: str = "continuous"
    step: float | None = None
    degree: int | None = None
    grid: int | None = None

    @property
    def discrete(self) -> bool:
        return self.kind == "discrete"

    @property
    def sampled(self) -> bool:
        return self.kind == "sampled"


@dataclass(frozen=True, eq=False)
class Problem:
    """An immutable, validated problem (numpy arrays with checked shapes).

    Attributes
    ----------
    name : str
    A, B : tuple of ndarray
        The vertices A_i (n_x x n_x) and B_i (n_x x n_u), i = 1..N, of the polytope (1).
    H, h : ndarray, float
        Initial set I = E(H, h) = {x : x'Hx <= h}, eq. (10); with ``initial_polytope``,
        I(h) = sqrt(h) conv{v_j} and H an enclosing ellipsoid (not a condition).
    S, s : ndarray, float
        Safe set S = E(S, s), eq. (11), intersected with ``safe_faces``; when ``S_given`` is
        false the safe set is the faces alone and S an enclosing ellipsoid (not a condition).
    u_max : ndarray or None
        mu_0(j), j = 1..n_u; ``None`` when there is no saturation.
    K : ndarray or None
        A given gain (problem P1), ``None`` for co-design (problem P2).
    vertex_params : tuple of dict or None
        For a parametric system, each vertex's parameter values.
    time : TimeModel
        Continuous (default) or discrete time (``time`` in the file).
    parameters : dict or None
        For a parametric system (see :mod:`lmisafe.uncertainty`): ``intervals`` (name ->
        [lo, hi], as declared), ``A`` and ``B`` (the entries as written), ``warnings`` and
        ``notes`` (what the multi-affinity check found).
    """

    name: str
    A: tuple[np.ndarray, ...]
    B: tuple[np.ndarray, ...]
    H: np.ndarray
    h: float
    S: np.ndarray
    s: float
    u_max: np.ndarray | None = None
    K: np.ndarray | None = None
    design: DesignOptions = field(default_factory=DesignOptions)
    solver: SolverOptions = field(default_factory=SolverOptions)
    description: str | None = None
    parameters: dict[str, Any] | None = None
    vertex_params: tuple[dict[str, float], ...] | None = None
    source: str = "<problem>"
    state_signals: tuple[Signal, ...] = ()
    input_signals: tuple[Signal, ...] = ()
    #: A polytope initial set (box or vertices, :mod:`lmisafe.model.polyhedra`): I(h) =
    #: sqrt(h) conv{v_j}; H is then an enclosing ellipsoid, for balancing and display only.
    initial_polytope: InitialPolytope | None = None
    #: Polyhedral faces of the safe set (box and/or half-spaces), intersected with E(S, s)
    #: when ``S_given``; otherwise S is an enclosing ellipsoid, for balancing and display only.
    safe_faces: SafeFaces | None = None
    S_given: bool = True
    #: The loop before assembly (:mod:`lmisafe.model.loop`): with an ``output`` or a dynamic
    #: controller, A, B and K are the closed loop's in zeta = (x, xc), and the sets (H, S,
    #: ``initial_polytope``, ``safe_faces``) live on the first :attr:`n_set` coordinates.
    loop: Loop | None = None
    #: R = [0; I] (n_x x n_c): where a designed anti-windup gain enters (in the program's
    #: coordinates: balancing maps it with the state); None without anti-windup design.
    aw_input: np.ndarray | None = None
    #: y = C x in the program's coordinates when the controller is designed from the output
    #: (structure ``output``: :mod:`lmisafe.methods.structures`); balancing maps it with the
    #: state (C~ = C T); None otherwise.  The certificate keeps the user's C (``loop.C``).
    output_C: np.ndarray | None = None
    #: A bounded disturbance input w (issue 29, :mod:`lmisafe.model.disturbance`), or None.
    disturbance: Disturbance | None = None
    #: The performance output z = Cz x + Dz sat(u) of the L2 gain (issue 29), or None.
    performance: Performance | None = None

    @property
    def states(self) -> tuple[Signal, ...]:
        """The states' names and units: the file's ``states``, else ``x1 .. xn``; then a
        dynamic controller's ``xc1 .. xcm``."""
        plant = self.state_signals or default_signals("x", self.n_set)
        return plant + default_signals("xc", self.n_x - self.n_set)

    @property
    def inputs(self) -> tuple[Signal, ...]:
        """The inputs' names and units: the file's ``inputs``, else ``u1 .. um``."""
        return self.input_signals or default_signals("u", self.n_u)

    def safe_volume(self) -> float:
        """The volume of the safe set: the ellipsoid E(S, s) when the file gives S (its
        faces, if any, are not subtracted: the ratio then reads against the ellipsoid), else
        the polytope of its faces (:meth:`lmisafe.model.polyhedra.SafeFaces.volume`)."""
        from lmisafe.model.sets import volume

        if self.S_given or self.safe_faces is None:
            return volume(self.S, self.s)
        return self.safe_faces.volume()

    time: TimeModel = field(default_factory=TimeModel)

    @property
    def discrete(self) -> bool:
        """A discrete-time model (``time.kind: discrete``)."""
        return self.time.discrete

    @property
    def n_x(self) -> int:
        """Number of states."""
        return int(self.A[0].shape[0])

    @property
    def structure(self) -> str:
        """The controller structure (:mod:`lmisafe.model.loop`): ``state``, ``output-given``,
        ``output``, ``dynamic`` or ``anti-windup`` (:attr:`lmisafe.methods.Method.structures`
        says which methods take which)."""
        loop = self.loop
        if loop is None:
            return "state"
        if loop.dynamic is not None:
            return "anti-windup" if loop.Ec_design else "dynamic"
        return "output-given" if loop.K_output is not None else "output"

    @property
    def n_set(self) -> int:
        """The coordinates the initial and safe sets constrain: the plant's states, the
        first :attr:`n_set` of the closed loop's (all of them without a dynamic
        controller)."""
        return self.n_x if self.loop is None else self.loop.n_x

    @property
    def n_u(self) -> int:
        """Number of inputs."""
        return int(self.B[0].shape[1])

    @property
    def N(self) -> int:
        """Number of vertices of the polytope (1 for a nominal system, Remark 4)."""
        return len(self.A)

    @property
    def saturated(self) -> bool:
        return self.u_max is not None

    @property
    def warnings(self) -> tuple[str, ...]:
        """Coverage warnings of a parametric system: entries not affine in a parameter, so
        the vertices may not cover the parameter box (``--strict`` makes them errors)."""
        return tuple(self.parameters.get("warnings", ())) if self.parameters else ()

    @property
    def notes(self) -> tuple[str, ...]:
        """Facts the multi-affinity check proved (e.g. m entering only through 1/m)."""
        return tuple(self.parameters.get("notes", ())) if self.parameters else ()

    @property
    def method(self) -> str:
        """The method to run (``design.method``).  A problem from the public loaders
        (:func:`lmisafe.load_problem`, :func:`lmisafe.problem_from_dict`) always has one: the
        file's, else the registry's default for this problem
        (:func:`lmisafe.methods.resolve`)."""
        if self.design.method is None:
            raise ValueError(
                f"{self.source}: no method resolved (load it with lmisafe.load_problem)"
            )
        return self.design.method

    @property
    def formulation(self) -> str:
        """The formulation to run (``design.formulation``).  A problem from the public
        loaders always has one: the file's, else the registry's default for its method
        (:func:`lmisafe.methods.resolve`)."""
        if self.design.formulation is None:
            raise ValueError(
                f"{self.source}: no formulation resolved (load it with lmisafe.load_problem)"
            )
        return self.design.formulation

    def to_dict(self) -> dict[str, Any]:
        """The problem in the YAML file's shape, vertices listed explicitly (plain lists).

        A parametric system also keeps its declaration (``parameters``, the ``A``/``B``
        expressions) and each vertex's ``params``; :func:`problem_from_dict` re-loads that
        form, using the listed vertices after checking that the parameters generate them.
        """
        system: dict[str, Any] = {}
        if self.parameters is not None:
            for key, src in (("parameters", "intervals"), ("A", "A"), ("B", "B")):
                system[key] = copy.deepcopy(self.parameters[src])
        system["vertices"] = [
            {"A": a.tolist(), "B": b.tolist()}
            | ({"params": dict(self.vertex_params[i])} if self.vertex_params else {})
            for i, (a, b) in enumerate(
                zip(*((self.loop.A, self.loop.B) if self.loop else (self.A, self.B)), strict=True)
            )
        ]
        out: dict[str, Any] = {"name": self.name}
        if self.description:
            out["description"] = self.description
        if self.state_signals:
            out["states"] = [sig.to_dict() for sig in self.state_signals]
        if self.input_signals:
            out["inputs"] = [sig.to_dict() for sig in self.input_signals]
        out["system"] = system
        if self.time != TimeModel():  # continuous files and certificates are unchanged
            out["time"] = {"kind": self.time.kind} | (
                {"step": self.time.step} if self.time.step is not None else {}
            )
            for key in ("degree", "grid"):
                if getattr(self.time, key) is not None:
                    out["time"][key] = getattr(self.time, key)
        if self.u_max is not None:
            out["saturation"] = {"u_max": self.u_max.tolist()}
        if self.initial_polytope is not None:
            out["initial"] = self.initial_polytope.to_dict() | {"h": self.h}
        else:
            out["initial"] = {"H": self.H.tolist(), "h": self.h}
        out["safe"] = {"S": self.S.tolist(), "s": self.s} if self.S_given else {}
        if self.safe_faces is not None:
            out["safe"].update(self.safe_faces.to_dict())
        if self.loop is not None:
            out.update(self.loop.to_dict())
        elif self.K is not None:
            out["controller"] = {"K": self.K.tolist()}
        if self.disturbance is not None:
            out["disturbance"] = self.disturbance.to_dict()
        if self.performance is not None:
            out["performance"] = self.performance.to_dict()
        d = self.design
        out["design"] = {
            "method": self.method,
            "objective": d.objective,
            "formulation": self.formulation,
            "sigma1": "auto" if d.sigma1_auto else d.sigma1,
            "margin": d.margin,
            "input_bound": d.input_bound,
            "y_max": d.y_max,
        }
        if d.pieces != 1:
            out["design"]["pieces"] = d.pieces
        if d.gain_digits is not None:
            out["design"]["gain_digits"] = d.gain_digits
        out["solver"] = {
            "name": self.solver.name,
            "fallback": self.solver.fallback,
            "verbose": self.solver.verbose,
        } | ({"time_limit": self.solver.time_limit} if self.solver.time_limit else {})
        return out

    def with_safe_scaled(self, c: float) -> Problem:
        """The safe set grown by the level factor c: E(S, c s), and every face f'x <= g to
        f'x <= sqrt(c) g (the same sqrt(c) on lengths as the ellipsoid's)."""
        faces = self.safe_faces
        if faces is not None:
            faces = faces.with_g(faces.g * float(np.sqrt(c)))
        return self.with_changes(s=self.s * c, safe_faces=faces)

    def with_face_scaled(self, k: int, c: float) -> Problem:
        """Face k of the safe set f_k'x <= g_k moved to f_k'x <= c g_k (a box limit b_k to
        c b_k), everything else as it is."""
        faces = self.safe_faces
        if faces is None:
            raise ValueError("the safe set has no faces")
        g = faces.g.copy()
        g[k] *= c
        return self.with_changes(safe_faces=faces.with_g(g))

    def with_certified(self, changes: dict[str, Any]) -> Problem:
        """The problem a certificate is about, from a formulation's ``problem_changes``:
        fields of the Problem (``h`` of max-h) and, for a disturbance, ``disturbance_level``
        (max-disturbance's certified level) and ``disturbance_scalar`` (the program's rho or
        lambda)."""
        ch = dict(changes)
        level = ch.pop("disturbance_level", None)
        fixed = ch.pop("disturbance_scalar", None)
        out = self.with_changes(**ch) if ch else self
        dist = out.disturbance
        if dist is not None and (level is not None or fixed is not None):
            if level is not None:
                dist = dist.with_level(level)
            if fixed is not None:
                dist = dist.with_scalar(fixed)
            out = out.with_changes(disturbance=dist)
        return out

    def with_changes(self, **changes: Any) -> Problem:
        """A copy with some fields replaced (no re-validation: use for derived problems)."""
        return replace(self, **changes)
