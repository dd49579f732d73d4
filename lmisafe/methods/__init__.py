"""The method registry: one entry per theorem, each with its formulation *and* its checks.

A method cannot be added without its verification: :class:`Method` requires both
``formulate`` (the cvxpy program, importing cvxpy only when called) and ``conditions`` (the
numpy/rational statement of what a certificate of this method must satisfy), plus the
certificate fields that the conditions read.

=====================  =====================================================================
name                   what it is
=====================  =====================================================================
theorem4               Theorem 4 with OP2 (28): co-design of K and E(P, p) under saturation
theorem4-analysis      Theorem 4's LMIs with K given (R = K W): barrier for a given K under
                       saturation (problem P1 for model (7))
corollary5             Corollary 5: co-design without saturation
theorem3               Theorem 3 with OP1 (21): barrier E(P(alpha), p) for a given K, no
                       saturation (problem P1 for model (3))
dt-theorem4            discrete time (``time.kind: discrete``): common W, the discrete
                       generalized sector condition (``-analysis``: K given)
dt-dilated             discrete time: vertex W_i, common slack X (constant alpha)
dt-dilated-tv          discrete time: the same at every pair of vertices (time-varying alpha)
dt-theorem3            discrete time, K given, no saturation: vertex P_i, common slack X
sd-theorem4            sampled data (``time.kind: sampled``): the continuous plant with the
                       input held, certified at the samples and between them (cover of the
                       sampled plant, :mod:`lmisafe.model.sampled`)
=====================  =====================================================================
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

from lmisafe.errors import InputError
from lmisafe.methods.conditions import Condition

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation
    from lmisafe.model.problem import Problem

__all__ = [
    "CONTINUOUS",
    "DESIGNS",
    "DISCRETE",
    "GIVEN",
    "IGNORES",
    "REGISTRY",
    "SAMPLED",
    "USES",
    "Field",
    "Method",
    "Monotone",
    "all_methods",
    "default_method",
    "get_method",
    "register",
    "resolve",
]

#: ``Method.gain``: the method designs K (problem P2) or takes it from ``controller.K`` (P1).
DESIGNS, GIVEN = "designs", "given"
#: ``Method.saturation``: the method's model uses the limits mu_0 (model (7)) or not (3).
USES, IGNORES = "uses", "ignores"
#: ``Method.time``: the time kind of the model the method's theorem is about (``time.kind``):
#: ``sampled`` is the continuous plant under a sampled-and-held controller (issue 26).
CONTINUOUS, DISCRETE, SAMPLED = "continuous", "discrete", "sampled"

#: Monotone fields of feasibility (for sweeps): dotted-field regex -> (direction, reason).
#: ``decreasing``: feasible at v implies feasible at every smaller value.
Monotone = Mapping[str, tuple[str, str]]


@dataclass(frozen=True)
class Field:
    """A numeric certificate field that a method's conditions read.

    ``path`` is dotted (``barrier.P``); ``shape`` uses the symbols ``nx``, ``nu``, ``N`` or
    integers, ``()`` for a scalar; ``per_vertex`` means a list of N such matrices;
    ``symmetric`` means the stored matrix must be exactly symmetric (else the certificate is
    malformed: the conditions are stated for symmetric P).

    ``units`` says how the value changes with the units of the states and inputs, by the
    *index kind* of each of its axes: ``x`` (transforms like the state, x = T x~), ``x*``
    (like a row x', factor T^-T), ``u`` (like the input, u = D u~), ``u*`` (factor D^-1);
    ``()`` for a scalar that does not change.  A matrix of kinds (r, c) is F_r M~ F_c' in
    the user's coordinates (F_x = T, F_x* = T^-T, F_u = D, F_u* = D^-1): P is
    ``("x*", "x*")`` (P = T^-T P~ T^-1), K is ``("u", "x*")`` (K = D K~ T^-1), the sector
    multiplier T_s ``("u*", "u*")``.  ``None``: not declared (a solve in balanced
    coordinates then refuses the value; :mod:`lmisafe.methods.scaling`).
    """

    path: str
    shape: tuple[str | int, ...]
    per_vertex: bool = False
    symmetric: bool = False
    units: tuple[str, ...] | None = None
    #: A list of J = ``design.pieces`` items (``hull``), each one such matrix, or with
    #: ``per_vertex`` a list of N of them (J lists of N matrices).
    per_piece: bool = False


@dataclass(frozen=True)
class Method:
    """A registered method.

    Attributes
    ----------
    name : str
        Registry name (``design.method`` in the problem file, ``method`` in a certificate).
    title : str
        One line citing the paper, e.g. "Theorem 4 (LMIs (22)-(27)), OP2 (28)".
    fields : mapping
        Value name -> :class:`Field`, the certificate numbers the conditions use.
    conditions : callable
        values -> list of :class:`~lmisafe.conditions.Condition` (numpy / Fraction only).
    formulate : callable
        Problem -> :class:`~lmisafe.formulation.Formulation` (imports cvxpy when called).
    certified : str or callable
        What a valid certificate of this method proves, in words; or ``(formulation,
        vertices) -> str`` when the sentence depends on them (:meth:`certified_for`).
    objectives : tuple of str
        The ``design.objective`` values the formulation implements.
    formulations : tuple of str
        The ``design.formulation`` values; a certificate's ``formulation`` key selects the
        fields (``fields_by_formulation``, else ``fields``) and is passed to ``conditions``
        as ``values["formulation"]``.
    default_formulation : str or None
        The formulation of a problem that names none (see :meth:`formulation_for`); ``None``:
        ``exact`` if the method has it, else its first.
    fields_by_formulation : mapping or None
        Formulation -> fields, for formulations whose certificates carry other numbers
        (the exact formulation has no sigma1, sigma2).
    problem_requires : tuple of str
        Sections the embedded problem must have (``saturation`` for Theorem 4,
        ``controller`` for a given gain); used by the published JSON Schema.
    label : str
        Short name for plots and tables ("Theorem 4, K given").
    gain : str
        ``designs`` (co-design, problem P2: a given ``controller.K`` is an error) or ``given``
        (problem P1: ``controller.K`` is required).
    saturation : str
        ``uses`` (model (7): a ``saturation`` section is required) or ``ignores`` (model (3):
        limits in the file are not part of what the certificate proves).
    default_rank : int or None
        The default method for a problem that names none is the registered one, among those
        whose ``gain`` and ``saturation`` fit the problem, with the smallest rank (``None``:
        never a default).
    monotone : mapping
        Fields in which feasibility of the method's LMIs is proved monotone, for the
        formulations in ``monotone_formulations`` (sweeps imply verdicts from them).
    solver_size : callable or None
        Problem -> (m, cone orders): the number of scalar variables and the order of every
        PSD cone of the formulation, for the solve policy's memory estimate of ipm.
    unsaturated : str or None
        The method that solves the same design without saturation (``lmisafe compare``'s
        price-of-saturation rows).
    report_notes : callable or None
        Certificate mapping -> extra lines for the design report (e.g. a gain bound).
    variables : mapping
        The certificate's informational ``variables`` (the solver's W, Y, Z, R...) as
        :class:`Field` s with their ``units`` (the conditions do not read them; the change of
        coordinates maps them back like the fields).
    time : str
        ``continuous`` (x' = A x + B u, the paper's methods) or ``discrete``
        (x+ = A x + B u): the ``time.kind`` of the problems it applies to.
    alpha_varying : bool
        The certificate claims time-varying alpha (a common barrier; default) or only each
        constant alpha: ``lmisafe compare``'s column; ``lmisafe simulate`` of a discrete-time
        certificate that claims it adds switching-alpha attacks.
    pieces, scalar_search : bool
        See the attributes' comments.
    """

    name: str
    title: str
    fields: Mapping[str, Field]
    conditions: Callable[[Mapping[str, Any]], list[Condition]]
    formulate: Callable[[Problem], Formulation]
    certified: str | Callable[[str, int], str]
    objectives: tuple[str, ...] = ("max-trace", "feasibility")
    formulations: tuple[str, ...] = ("paper",)
    default_formulation: str | None = None
    fields_by_formulation: Mapping[str, Mapping[str, Field]] | None = None
    problem_requires: tuple[str, ...] = ()
    label: str = ""
    gain: str = DESIGNS
    saturation: str = IGNORES
    default_rank: int | None = None
    monotone: Monotone = field(default_factory=dict)
    monotone_formulations: tuple[str, ...] = ("paper",)
    solver_size: Callable[[Problem], tuple[int, list[int]]] | None = None
    unsaturated: str | None = None
    report_notes: Callable[[Mapping[str, Any]], list[str]] | None = None
    variables: Mapping[str, Field] = field(default_factory=dict)
    time: str = CONTINUOUS
    #: Whether the method's containments ask the set kinds (:mod:`lmisafe.model.polyhedra`:
    #: box and vertex initial sets, box and half-space safe sets) in the exact formulation,
    #: through :class:`lmisafe.methods.containment.SetContainment` and the builders of
    #: :mod:`lmisafe.methods.conditions`; a method that states its own containments on
    #: ellipsoids only (Theorem 3's P_i, the sampled-data inter-sample condition) does not.
    polyhedral_sets: bool = False
    #: Whether the method reads ``design.pieces`` (else a value other than 1 is an error).
    pieces: bool = False
    #: Whether what is certified holds for time-varying alpha(t) (a barrier common to every
    #: alpha) or only for each constant alpha (a barrier B(alpha)): ``lmisafe compare``'s
    #: column, and ``simulate``'s switching-alpha attacks on discrete-time certificates.
    alpha_varying: bool = True
    #: Whether max-h searches scalars that are fixed in each program (the dilation's xi, the
    #: hull's lambda) and keeps the best: its answer can then exceed the feasibility boundary
    #: in h of the one program that a fixed-h design (or a sweep, a bisection) solves.
    scalar_search: bool = False
    #: The controller structures the method takes (:attr:`Problem.structure`, from
    #: :mod:`lmisafe.model.loop`): ``state`` (full-state u = sat(Kx)), ``output-given``
    #: (a given u = sat(K y), analysed as K C), ``output`` (a static output gain designed),
    #: ``dynamic`` (a given dynamic controller, with or without a given anti-windup gain),
    #: ``anti-windup`` (the anti-windup gain designed).
    structures: tuple[str, ...] = ("state",)
    #: Whether the conditions are affine in K for the other numbers fixed (K enters only
    #: through A_i + B_i K, (K - G)_(j), K X ...): the certificate's gain radius
    #: (:mod:`lmisafe.checking.gain_radius`) is derived and checked only then.
    gain_affine: bool = True
    #: The method that certifies a *given* K for the same model (problem P1), e.g.
    #: ``theorem4-analysis`` for ``theorem4``: ``design.gain_digits`` rounds the designed K
    #: and certifies the rounded one with it.
    analysis: str | None = None
    #: Whether the method takes a ``disturbance`` (issue 29): its decrease LMIs gain the
    #: blocks of :mod:`lmisafe.methods.disturbance` and its conditions re-check them.
    disturbances: bool = False

    def fits(self, problem: Problem) -> bool:
        """Whether the problem's sections are what this method takes (gain, saturation)."""
        gain_ok = (problem.K is not None) == (self.gain == GIVEN)
        time_ok = problem.time.kind == self.time
        structure_ok = problem.structure in self.structures
        return (
            gain_ok and time_ok and structure_ok and problem.saturated == (self.saturation == USES)
        )

    def certified_for(self, formulation: str, vertices: int) -> str:
        """The sentence a valid certificate of this formulation, for a system with this many
        vertices, earns (see :mod:`lmisafe.methods.claims`)."""
        c = self.certified
        return c if isinstance(c, str) else c(formulation, vertices)

    def formulation_for(self, problem: Problem) -> str:
        """The formulation ``problem`` runs in: the file's ``design.formulation``, else
        ``default_formulation``, else ``exact`` if the method has it (its containments are
        lossless, :mod:`lmisafe.methods.containment`), else the method's first.
        ``design.sigma1: auto`` without a formulation means the paper's (only it has a sigma1
        to search)."""
        d = problem.design
        if d.formulation is not None:
            return d.formulation
        if d.sigma1_auto and "paper" in self.formulations:
            return "paper"
        if self.default_formulation is not None:
            return self.default_formulation
        return "exact" if "exact" in self.formulations else self.formulations[0]

    def warnings(self, problem: Problem) -> list[str]:
        """What a result of this method on ``problem`` should be read with (the CLI prints
        them with the problem's diagnostics, on stderr): the sigma1 trap of the paper's
        (22)-(25) with sigma1 fixed (:func:`lmisafe.methods.containment.sigma1_warnings`),
        for the methods that share those containments (the ones with the exact formulation,
        which replaces them).  It costs something only with p < 1, i.e. for the methods that
        use saturation (Theorem 4: (27) is stated on E(P, 1))."""
        if "exact" not in self.formulations:
            return []
        from lmisafe.methods.containment import sigma1_warnings

        return sigma1_warnings(problem, level_below_one=self.saturation == USES)

    def validate(self, problem: Problem) -> None:
        """Usage errors of this method on ``problem`` (InputError naming the field, exit 2)."""
        src = problem.source

        def fail(fld: str, expected: str, found: str) -> InputError:
            return InputError("", source=src, field=fld, expected=expected, found=found)

        m, d = self.name, problem.design
        if problem.time.kind != self.time:
            same = [x.name for x in all_methods() if x.time == problem.time.kind]
            raise fail(
                "design.method",
                f"a method for time.kind {problem.time.kind} ({', '.join(same) or 'none'})",
                f"{m}, a method for time.kind {self.time}",
            )
        if problem.structure not in self.structures:
            fitting = [x.name for x in all_methods() if problem.structure in x.structures]
            raise fail(
                "design.method",
                f"a method for a {STRUCTURE_WORDS[problem.structure]} "
                f"({', '.join(fitting) or 'none'})",
                f"{m}, a method for {' or '.join(STRUCTURE_WORDS[k] for k in self.structures)}",
            )
        if problem.n_set < problem.n_x and d.formulation != "exact":
            raise fail(
                "design.formulation",
                "exact with a dynamic controller (the sets constrain the plant's states only, "
                "which the exact containments state on the barrier's section and projection)",
                repr(d.formulation),
            )
        if self.saturation == USES and not problem.saturated:
            alt = [x for x in all_methods() if x.saturation != USES]
            raise fail(
                "design.method",
                f"a saturation section (mu_0) for {m}",
                "no saturation; use " + " or ".join(f"{x.name} ({_gain_words(x)})" for x in alt),
            )
        if self.gain == GIVEN and problem.K is None:
            raise fail("controller.K", f"a given gain for {m} (problem P1)", "nothing (missing)")
        if d.objective not in self.objectives:
            raise fail(
                "design.objective",
                f"one of {', '.join(self.objectives)} for {m}",
                repr(d.objective),
            )
        if d.formulation not in self.formulations:
            raise fail(
                "design.formulation",
                f"one of {', '.join(self.formulations)} for {m}",
                repr(d.formulation),
            )
        poly = [
            fld
            for fld, there in (
                ("initial", problem.initial_polytope is not None),
                ("safe", problem.safe_faces is not None),
            )
            if there
        ]
        if poly and (not self.polyhedral_sets or d.formulation != "exact"):
            takes = " / ".join(x.name for x in all_methods() if x.polyhedral_sets)
            raise fail(
                poly[0],
                f"ellipsoids for {m} with formulation {d.formulation} (boxes, vertices and "
                f"half-spaces need the exact formulation of {takes})",
                "a box, vertices or half-spaces",
            )
        if d.sigma1_auto and d.formulation != "paper":
            raise fail(
                "design.sigma1",
                "a number (ignored) or auto only with design.formulation: paper",
                "auto with the exact formulation, which has no sigma1",
            )
        self._validate_disturbance(problem, fail)
        if not self.pieces and d.pieces != 1:
            takes = " / ".join(x.name for x in all_methods() if x.pieces)
            raise fail("design.pieces", f"1 for {m} (only {takes} reads it)", repr(d.pieces))
        if d.gain_digits is not None and self.analysis is None:
            takes = " / ".join(x.name for x in all_methods() if x.analysis)
            raise fail(
                "design.gain_digits",
                f"a method whose rounded gain can be certified with K given ({takes})",
                f"gain_digits with {m}"
                + (" (K is given: round it in the file)" if self.gain == GIVEN else ""),
            )
        if self.gain == DESIGNS and problem.K is not None:
            given = " / ".join(x.name for x in all_methods() if x.gain == GIVEN)
            raise fail(
                "controller.K",
                f"no given gain for {m} (it designs K)",
                f"a gain; remove it or use {given}",
            )

    def _validate_disturbance(self, problem: Problem, fail: Callable[..., InputError]) -> None:
        """A disturbance needs a method that takes one, in the exact formulation;
        ``max-disturbance`` needs a disturbance (issue 29)."""
        d, dist = problem.design, problem.disturbance
        gain = d.objective == "min-l2-gain"
        if (gain or problem.performance is not None) and (dist is None or dist.kind != "energy"):
            raise fail(
                "disturbance",
                "an energy-bounded disturbance with performance / objective min-l2-gain",
                "none" if dist is None else f"a disturbance of class {dist.kind}",
            )
        if gain and problem.performance is None:
            raise fail("performance", "Cz (and Dz) for objective min-l2-gain", "nothing (missing)")
        if dist is None:
            if d.objective == "max-disturbance":
                raise fail(
                    "disturbance",
                    "a disturbance section for objective max-disturbance",
                    "nothing (missing)",
                )
            return
        if not self.disturbances:
            takes = " / ".join(x.name for x in all_methods() if x.disturbances)
            raise fail(
                "disturbance",
                f"no disturbance for {self.name} (only {takes} take one)",
                f"a disturbance of class {dist.kind}",
            )
        if d.formulation != "exact":
            raise fail(
                "design.formulation",
                "exact with a disturbance (its LMIs are stated on B = E(P, 1))",
                repr(d.formulation),
            )
        if dist.E[0].shape[0] != problem.n_x:
            raise fail("disturbance.E", f"{problem.n_x} rows (n_x)", f"{dist.E[0].shape[0]}")
        if len(dist.E) != problem.N:
            raise fail("disturbance.E", f"one matrix per vertex ({problem.N})", f"{len(dist.E)}")

    def monotone_in(self, param: str, formulation: str) -> tuple[str | None, str]:
        """(direction, reason) of feasibility in the dotted field ``param``, or (None, why)."""
        import re

        if not self.monotone or formulation not in self.monotone_formulations:
            return None, f"no monotonicity is assumed for method {self.name}"
        for pattern, (direction, reason) in self.monotone.items():
            if re.fullmatch(pattern, param.replace(" ", "")):
                return direction, reason
        return None, f"feasibility is not known to be monotone in {param}"

    def fields_for(self, formulation: str) -> Mapping[str, Field]:
        """The certificate fields the conditions read for ``formulation``."""
        if self.fields_by_formulation and formulation in self.fields_by_formulation:
            return self.fields_by_formulation[formulation]
        return self.fields


#: The controller structures in words (:attr:`Method.structures`).
STRUCTURE_WORDS = {
    "state": "full-state feedback",
    "output-given": "given static output feedback",
    "output": "static output feedback design",
    "dynamic": "given dynamic controller",
    "anti-windup": "anti-windup design",
}

REGISTRY: dict[str, Method] = {}


def register(method: Method) -> Method:
    REGISTRY[method.name] = method
    return method


def get_method(name: str, source: str = "", field: str = "method") -> Method:
    """The registered method ``name``, or an InputError listing the known ones."""
    _load_all()
    if name not in REGISTRY:
        raise InputError(
            "",
            source=source or None,
            field=field,
            expected="one of " + ", ".join(sorted(REGISTRY)),
            found=repr(name),
        )
    return REGISTRY[name]


def all_methods() -> list[Method]:
    """Every registered method, in registration order."""
    _load_all()
    return list(REGISTRY.values())


def _gain_words(m: Method) -> str:
    return "co-design" if m.gain == DESIGNS else "given K"


def default_method(problem: Problem) -> Method:
    """The method for a problem whose file names none: the best-ranked one that fits."""
    fitting = [m for m in all_methods() if m.default_rank is not None and m.fits(problem)]
    if not fitting:
        structure = STRUCTURE_WORDS[problem.structure]
        same = [m.name for m in all_methods() if problem.structure in m.structures]
        sat = "with" if problem.saturated else "without"
        raise InputError(
            "",
            source=problem.source,
            field="design.method",
            expected=f"a method for a {structure}, time.kind {problem.time.kind}, {sat} saturation",
            found=f"none registered (methods for a {structure}: {', '.join(same) or 'none'})",
        )
    return min(fitting, key=lambda m: m.default_rank or 0)


def resolve(problem: Problem) -> Problem:
    """The problem with its method named (the file's, else :func:`default_method`), its
    formulation named (the file's, else :meth:`Method.formulation_for`) and checked by that
    method's :meth:`Method.validate` (InputError, exit 2)."""
    name = problem.design.method
    if name is None:
        method = default_method(problem)
        problem = problem.with_changes(design=replace(problem.design, method=method.name))
    else:
        method = get_method(name, problem.source, field="design.method")
    if problem.design.formulation is None:
        chosen = method.formulation_for(problem)
        problem = problem.with_changes(design=replace(problem.design, formulation=chosen))
    method.validate(problem)
    return problem


#: Modules of this package that define no method (shared LMIs and helpers).  Every other
#: module in ``lmisafe/methods/`` is a method module, imported by :func:`_load_all` for its
#: ``register(...)`` calls: adding a method is adding one module.
SHARED_MODULES = frozenset(
    {
        "claims",
        "conditions",
        "containment",
        "disturbance",
        "formulation",
        "loading",
        "objectives",
        "operator",
        "scaling",
        "structures",
    }
)


def _load_all() -> None:
    """Import every method module (once) so that the registry is complete."""
    global _LOADED
    if _LOADED:
        return
    import importlib
    import pkgutil

    for info in pkgutil.iter_modules(__path__):
        if not info.ispkg and info.name not in SHARED_MODULES and not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}")
    _LOADED = True


_LOADED = False
