"""One program, end to end: problem -> formulation -> solve policy -> certificate -> check.

:func:`design_once` is what every design, sweep point and search step runs;
:func:`lmisafe.studies.design.design` (``lmisafe.design``) adds the searches.

The program is solved in balanced coordinates (:mod:`lmisafe.methods.scaling`): the
formulation is built on the scaled problem (:func:`build_formulation`), the extracted numbers
are mapped back to the user's coordinates (:func:`user_sections`) before the certificate is
built, and the certificate embeds the user's problem and is verified there, unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from lmisafe import __version__
from lmisafe.checking.certificate import Certificate
from lmisafe.checking.infeasibility import HurwitzEvidence
from lmisafe.checking.verify import Report, verify_certificate, with_gain_radius
from lmisafe.methods import GIVEN, IGNORES, get_method
from lmisafe.methods.scaling import Scaling, balance
from lmisafe.model.problem import Problem
from lmisafe.solving.settings import DEFAULT_SETTINGS, SolverSettings
from lmisafe.status import Status

if TYPE_CHECKING:
    from lmisafe.checking.infeasibility import FarkasEvidence
    from lmisafe.methods.formulation import Formulation
    from lmisafe.solving.policy import Attempt

__all__ = [
    "DesignResult",
    "build_formulation",
    "closed_loop_precheck",
    "design_once",
    "scaling_of",
    "user_sections",
]


@dataclass
class DesignResult:
    """Outcome of :func:`design`.

    Attributes
    ----------
    status : Status
        ``feasible`` (a certificate that passed the independent check), ``infeasible`` or
        ``failed`` (solver or numerical failure; nothing trusted).  A ``str`` enum: it
        equals those strings.
    message : str
    certificate : dict or None
        The certificate (plain JSON types), only when feasible.
    report : Report or None
        The independent check of the certificate.
    attempts : list of Attempt
    evidence : FarkasEvidence or None
        For ``infeasible``: the Farkas certificate that proved it (checked in float;
        :mod:`lmisafe.checking.infeasibility`).
    infeasibility : dict or None
        For ``infeasible``: the infeasibility certificate (a certificate document of kind
        ``infeasibility``), which ``lmisafe verify`` re-checks like any other.
    """

    status: Status
    message: str
    problem: Problem
    certificate: dict[str, Any] | None = None
    report: Report | None = None
    attempts: list[Attempt] = field(default_factory=list)
    evidence: FarkasEvidence | HurwitzEvidence | None = None
    infeasibility: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        self.status = Status(self.status)

    @property
    def return_code(self) -> int:
        return self.status.exit_code

    def _repr_html_(self) -> str:  # Jupyter
        from lmisafe.checking.html import design_html

        return design_html(self)

    @property
    def feasible(self) -> bool:
        return self.status is Status.FEASIBLE


def build_formulation(problem: Problem, scaling: Scaling | None = None) -> Formulation:
    """The cvxpy formulation of the problem's method, in balanced coordinates (imports cvxpy).

    Parameters
    ----------
    problem : Problem
        In the user's coordinates.
    scaling : Scaling, optional
        The change of coordinates to build in; default :func:`~lmisafe.methods.scaling.balance`
        of ``problem``.  A sweep passes the scaling of the program it re-solves, so that the
        program built at another value is compared with it in the same coordinates.

    Returns
    -------
    Formulation
        Built on ``scaling.scale(problem)``, with :attr:`~Formulation.scaling` set: its
        :meth:`~Formulation.set_data` takes user problems for the rest of its life.
    """
    if scaling is None:
        scaled, scaling = balance(problem)
    else:
        scaled = scaling.scale(problem)
    form = get_method(problem.method).formulate(scaled)
    form.scaling = scaling
    if form.bounded_note and not scaling.D_is_identity:
        form.bounded_note += " in balanced coordinates (u = D u~: T~ = D T D)"
    return form


def scaling_of(form: Formulation, problem: Problem) -> Scaling:
    """The formulation's change of coordinates (the identity for one built without)."""
    if isinstance(form.scaling, Scaling):
        return form.scaling
    return Scaling.identity(problem.n_x, problem.n_u)


def user_sections(parts: dict[str, Any], problem: Problem, scaling: Scaling) -> dict[str, Any]:
    """A formulation's extracted sections in the user's coordinates.

    Each number is mapped by its declared rule (``Field.units``,
    :meth:`~lmisafe.methods.scaling.Scaling.to_user_sections`); a given gain is data, not a
    result, so ``controller.K`` is the problem's K itself (problem P1: the check compares it
    exactly), not its round trip through the balanced coordinates.
    """
    method = get_method(problem.method)
    out = scaling.to_user_sections(parts, method, problem.formulation)
    if method.gain == GIVEN and problem.K is not None and "controller" in out:
        out["controller"] = {**out["controller"], "K": np.array(problem.K, dtype=float)}
    ctl = out.get("controller", {})
    if "K_output" in ctl and problem.loop is not None:  # a designed output gain u = K y
        from lmisafe.model.loop import output_state_gain

        # K = K_output C in the user's units, from the mapped K_output itself (a state gain
        # mapped separately would differ from it by rounding)
        out["controller"] = {**ctl, "K": output_state_gain(ctl["K_output"], problem.loop.C)}
    return out


def _certificate(
    problem: Problem,
    parts: dict[str, Any],
    att: Attempt,
    form: Formulation,
    solver_margins: bool = True,
) -> Certificate:
    """The certificate of ``problem`` (user's coordinates) from the formulation's extracted
    ``parts`` (balanced), mapped back first; the scaling is recorded (``scaling``)."""
    scaling = scaling_of(form, problem)
    sections = user_sections(parts, problem, scaling)
    if get_method(problem.method).saturation == IGNORES and problem.u_max is not None:
        problem = problem.with_changes(u_max=None)  # what the method certifies: u = Kx
    sections["scaling"] = scaling.to_dict()
    if solver_margins:  # for the record only (the check never reads them)
        sections["solver_margins"] = form.solver_margins()
    sections["solver"] = {
        "name": att.solver,
        "status": att.status,
        "bounded": att.bounded,
        "solve_time": att.solve_time,
        "compile_time": att.compile_time,
        "wall_time": att.wall_time,
        "iterations": att.iterations,
    }
    return Certificate.build(
        method=problem.method,
        objective=problem.design.objective,
        formulation=problem.formulation,
        margin=problem.design.margin,
        problem=problem.to_dict(),
        sections=sections,
        lmisafe_version=__version__,
    )


def closed_loop_precheck(problem: Problem) -> tuple[str, HurwitzEvidence] | None:
    """For a given K: why no certificate can exist, with its proof, or None.

    Every vertex closed loop A_i + B_i K must be Hurwitz: it is necessary for (18) of
    Theorem 3 (which implies A_cl,i'P_i + P_i A_cl,i < 0) and for (26) of Theorem 4 (whose
    (1,1) block is A_cl,i'P + P A_cl,i < 0).  No solver: a vertex whose float eigenvalues
    have a real part >= 0 is then decided exactly (the characteristic polynomial of
    A_i + B_i K in rational arithmetic, Routh-Hurwitz), and only vertices proved not
    Hurwitz count; when none is, the LMIs decide (and a Farkas certificate proves it).

    A discrete-time problem (``time.kind: discrete``) needs a Schur A_i + B_i K (spectral
    radius < 1: (a) of ``dt-theorem4`` and the slack LMIs imply P - A_cl'P A_cl > 0), decided
    the same way (:func:`lmisafe.linalg.schur_stable` on the exact characteristic
    polynomial); the float test is then the spectral radius.
    """
    if problem.K is None:
        return None
    from lmisafe.linalg import exact_charpoly, routh_hurwitz, schur_stable, to_fractions

    discrete = problem.discrete
    stable = schur_stable if discrete else routh_hurwitz
    bad = []
    Kq = to_fractions(np.asarray(problem.K, dtype=float))
    for i, (A, B) in enumerate(zip(problem.A, problem.B, strict=True)):
        eig = np.linalg.eigvals(A + B @ problem.K)
        re = float(abs(eig).max()) if discrete else float(eig.real.max())
        if not re < (1.0 if discrete else 0.0):
            Acl = to_fractions(np.asarray(A, dtype=float)) + to_fractions(
                np.asarray(B, dtype=float)
            ).dot(Kq)
            if not stable(exact_charpoly(Acl)):
                bad.append((re, i + 1))
    if not bad:
        return None
    if discrete:
        re, worst = max(bad, key=lambda b: b[0])
        listed = ", ".join(str(i) for _, i in bad[:10]) + (", ..." if len(bad) > 10 else "")
        message = (
            f"infeasible: the discrete-time closed loop A_i + B_i K with the given K is not "
            f"Schur at vertex {worst} (spectral radius {re:.6g}); failing vertices: {listed} "
            f"of {problem.N}, proved exactly (Routh-Hurwitz on the bilinear transform of the "
            "characteristic polynomial, in rational arithmetic). No barrier exists for this K "
            f"(a Schur A_i + B_i K at every vertex is necessary for {problem.method}); nothing "
            "was solved"
        )
        return message, HurwitzEvidence([i for _, i in bad], discrete=True)
    re, worst = max(bad, key=lambda b: b[0])  # the first of the worst
    listed = ", ".join(str(i) for _, i in bad[:10]) + (", ..." if len(bad) > 10 else "")
    message = (
        f"infeasible: the closed loop A_i + B_i K with the given K is not Hurwitz at vertex "
        f"{worst} (largest eigenvalue real part {re:.6g}); failing vertices: {listed} of "
        f"{problem.N}, proved exactly (Routh-Hurwitz on the characteristic polynomial in "
        f"rational arithmetic). No barrier exists for this K (a Hurwitz A_i + B_i K at every "
        f"vertex is necessary for {problem.method}); nothing was solved"
    )
    return message, HurwitzEvidence([i for _, i in bad])


def design_once(
    problem: Problem,
    formulation: Formulation | None = None,
    *,
    solver_margins: bool = True,
    settings: SolverSettings = DEFAULT_SETTINGS,
) -> DesignResult:
    """One program: solve the problem's method and return a verified certificate, or say
    why not.  (:func:`lmisafe.studies.design.design` is the public entry: it also runs the
    searches that need a sequence of programs.)

    Parameters
    ----------
    problem : Problem
        From :func:`lmisafe.load_problem` (or :func:`lmisafe.problem_from_dict`).
    formulation : Formulation, optional
        A formulation built earlier for a problem of the same structure (a sweep re-uses
        it); its data are reset to ``problem``'s, scaled with the formulation's own scaling
        (fixed for its lifetime).
    solver_margins : bool
        Record each LMI's smallest eigenvalue in the solver's coordinates
        (``solver_margins``).  Evaluating them through cvxpy costs more than the solve on
        small problems, and the independent check does not read them, so a sweep that
        keeps no certificate turns them off.

    Returns
    -------
    DesignResult
        ``status`` is ``feasible`` only if the certificate passed :func:`verify_certificate`.
    """
    from lmisafe.solving.policy import run_policy
    from lmisafe.studies.refute import refuter

    pre = closed_loop_precheck(problem)
    if pre is not None:
        return DesignResult(Status.INFEASIBLE, pre[0], problem, evidence=pre[1])
    form = formulation if formulation is not None else build_formulation(problem)
    if formulation is not None:
        form.set_data(problem)
    holder: dict[str, Any] = {}

    def gate(att: Attempt) -> tuple[bool, Any]:
        try:
            parts = form.extract()
            changes = parts.pop("problem_changes", None)  # exact max-h: the certified h
            certified = problem.with_certified(changes) if changes else problem
            cert = _certificate(certified, parts, att, form, solver_margins)
            if solver_margins:  # a kept certificate states how far K may move (issue 31)
                cert = with_gain_radius(cert)
            # verify's own default (float, and exactly what float rounding leaves open):
            # what design calls verified is what `lmisafe verify` passes (issue 26)
            report = verify_certificate(cert)
        except (ValueError, ArithmeticError, TypeError) as e:  # singular W, NaN, ...
            att.message = (att.message + f" candidate unusable: {e}").strip()
            return False, None
        if not report.valid:
            att.message = (att.message + " " + report.message).strip()
            return False, None
        holder["report"] = report
        holder["problem"] = certified
        return True, cert

    refute = refuter(form, problem.n_x) if settings.prove_infeasibility else None
    outcome = run_policy(form, problem, gate, settings=settings, refute=refute)
    res = DesignResult(
        Status(outcome.verdict),
        outcome.message,
        problem,
        attempts=outcome.attempts,
        evidence=outcome.evidence,
    )
    if res.feasible:
        cert = outcome.accepted
        report = holder["report"]
        solver = {**cert.section("solver"), "attempts": [a.to_dict() for a in outcome.attempts]}
        if outcome.auto is not None:  # solver.name: auto -- what it chose and why
            solver["auto"] = outcome.auto
        cert = cert.with_sections(margins=[r.to_dict() for r in report.results], solver=solver)
        res.certificate = cert.document
        res.report = report
        res.problem = holder["problem"]
    elif res.status is Status.INFEASIBLE and outcome.evidence is not None:
        from lmisafe.checking.infeasibility import FarkasEvidence, proof_scope

        ev = outcome.evidence
        why = proof_scope(problem, ev.bounded, ev.radius) if isinstance(ev, FarkasEvidence) else ""
        if why:  # what verify would refuse is no proof here either: the two agree
            res.status, res.evidence = Status.UNDECIDED, None
            res.message = f"undecided: a solver said infeasible, but {why}"
            return res
        if formulation is not None and scaling_of(form, problem).differs_from(balance(problem)[1]):
            # proved in the coordinates of a program built for another problem (a sweep's):
            # a proof about this problem is stated in its own balanced coordinates (issue 26),
            # which is what verify rebuilds, so it is proved again there
            return design_once(problem, solver_margins=solver_margins, settings=settings)
        res.infeasibility = _infeasibility_certificate(problem, form, outcome).document
    return res


def _infeasibility_certificate(problem: Problem, form: Formulation, outcome: Any) -> Certificate:
    """The infeasibility certificate: the problem, the balanced coordinates the program was
    built in, and the Farkas evidence (:mod:`lmisafe.checking.infeasibility`)."""
    ev = outcome.evidence
    return Certificate.build(
        method=problem.method,
        objective=problem.design.objective,
        formulation=problem.design.formulation or "",
        margin=problem.design.margin,
        problem=problem.to_dict(),
        sections={
            "kind": "infeasibility",
            "farkas": {**ev.to_dict(), "claim": ev.claim(problem.design.margin)},
            "scaling": scaling_of(form, problem).to_dict(),
            "solver": {"attempts": [a.to_dict() for a in outcome.attempts]},
        },
        lmisafe_version=__version__,
    )
