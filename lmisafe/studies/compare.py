"""``lmisafe compare``: one problem under the paper's formulation (sigma1 fixed, sigma1
searched) and the exact one, with and without saturation.

For a co-design problem under saturation (Theorem 4) the same three variants are also run
with the saturation removed (Corollary 5): the difference is the price of saturation.  Every
number comes from a verified certificate (:func:`lmisafe.studies.design.design`); a variant that
does not certify shows its status.  The barrier is measured as a set
(:meth:`~lmisafe.checking.certificate.Certificate.barrier_measures`): trace and log det of
(P/p)^-1, vol(B)/vol(S),
and the largest certifiable h (a separate ``max-h`` run of the same variant).

The other registered methods that fit the problem (same gain rule and saturation; for
Theorem 4: ``pd-sector``, ``pd-dilated``, ``hull`` and ``hull-vertex`` with J = 2, 3, 4
pieces) follow, in
their exact formulation, with a column saying whether what they certify holds for
time-varying alpha or for each constant alpha only (``Method.alpha_varying``).  A barrier
that is no single ellipsoid has no trace / log det of (P/p)^-1: its size is vol B / vol S
*estimated* by sampling directions (``≈`` in the table;
:mod:`lmisafe.model.hull_sets`): the hull for ``hull``, and ∩_i E(W_i^-1, 1) (the set
certified whatever the constant alpha) for pd-dilated's vertex barriers; none for
hull-vertex (B(alpha) varies and no one set is certified).

References
----------
Lacerda & Silva, Theorem 4, Corollary 5, Remark 2, OP2 (28).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace
from typing import Any

from lmisafe.checking.certificate import Certificate
from lmisafe.errors import InputError
from lmisafe.methods import Method, all_methods, get_method, resolve
from lmisafe.model.problem import Problem

__all__ = ["CompareRow", "compare", "to_markdown"]


def supported(method: Method) -> bool:
    """compare runs the exact formulation, and the paper's (sigma1 fixed and auto) where the
    method has it."""
    return "exact" in method.formulations


@dataclass
class CompareRow:
    """One variant: what was run and what its verified certificate measures."""

    variant: str
    method: str
    formulation: str
    sigma1: float | str | None
    objective: str
    status: str
    trace_W: float | None = None
    trace_B: float | None = None
    logdet_B: float | None = None
    volume_ratio: float | None = None
    largest_h: float | None = None
    largest_h_status: str = ""
    time: float = 0.0
    time_largest_h: float = 0.0
    message: str = ""
    #: ``time-varying`` or ``constant``: the alpha(t) for which the certificate holds.
    alpha: str = ""
    #: Whether ``volume_ratio`` is a sampled estimate (a barrier that is no ellipsoid).
    volume_estimated: bool = False
    #: ``design.pieces`` of the run (``hull``).
    pieces: int = 1
    #: ``compare --bound``: the smallest h at which the gain of the largest-h certificate is
    #: falsified (:func:`lmisafe.studies.bounds.gain_bound`), and the any-controller h of the
    #: problem (:mod:`lmisafe.studies.viability`), ``None`` when not computed.
    h_upper: float | None = None
    h_any: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _takes_disturbance(pr: Problem) -> bool:
    """Whether the variant's method and formulation can certify the problem's disturbance
    (issue 29: only methods with ``disturbances``, exact formulation); a variant that cannot
    is left out of the table rather than shown as a failed design."""
    if pr.disturbance is None:
        return True
    return get_method(pr.method).disturbances and pr.design.formulation == "exact"


def _variants(problem: Problem) -> list[tuple[str, Problem]]:
    d = problem.design
    sigma1 = d.sigma1
    out = []
    bases = [("", problem)]
    unsat = get_method(problem.method).unsaturated
    if unsat is not None:
        nosat = problem.with_changes(
            u_max=None, design=replace(d, method=unsat), source=problem.source
        )
        bases.append(("no saturation, ", nosat))
    if problem.structure == "anti-windup":  # the same controller without anti-windup
        assert problem.loop is not None
        loop = replace(problem.loop, Ec_design=False)
        plain = problem.with_changes(loop=loop, aw_input=None, design=replace(d, method=None))
        plain = resolve(plain)
        bases.append(("without anti-windup, ", plain))
    for tag, base in bases:
        bd = base.design
        if "paper" not in get_method(base.method).formulations:
            out.append((f"{tag}exact", base.with_changes(design=replace(bd, formulation="exact"))))
            continue
        out.append(
            (
                f"{tag}paper, σ1 = {sigma1:g}",
                base.with_changes(
                    design=replace(bd, formulation="paper", sigma1=sigma1, sigma1_auto=False)
                ),
            )
        )
        out.append(
            (
                f"{tag}paper, σ1 auto",
                base.with_changes(design=replace(bd, formulation="paper", sigma1_auto=True)),
            )
        )
        out.append(
            (
                f"{tag}exact",
                base.with_changes(design=replace(bd, formulation="exact", sigma1_auto=False)),
            )
        )
    return [(tag, pr) for tag, pr in out if _takes_disturbance(pr)]


#: The numbers of pieces compare runs for a method that reads ``design.pieces``.
PIECES = (2, 3, 4)


def _alternatives(problem: Problem) -> list[tuple[str, Problem]]:
    """The other registered methods that fit the problem, exact formulation (J = PIECES for
    a method with pieces)."""
    out = []
    # one-ellipsoid methods with a paper formulation first, methods with pieces last
    order = sorted(all_methods(), key=lambda m: (m.pieces, "paper" not in m.formulations, m.name))
    for m in order:
        if m.name == problem.method or not m.fits(problem):
            continue
        form = "exact" if "exact" in m.formulations else m.formulations[0]
        d = replace(problem.design, method=m.name, formulation=form, sigma1_auto=False)
        if m.pieces:
            for J in PIECES:
                pr = problem.with_changes(design=replace(d, pieces=J))
                out.append((f"{m.name}, J = {J}", pr))
        else:
            out.append((m.name, problem.with_changes(design=d)))
    return [(tag, pr) for tag, pr in out if _takes_disturbance(pr)]


def _measures(cert: dict[str, Any]) -> tuple[dict[str, float | None], bool]:
    """The barrier's size: :meth:`Certificate.barrier_measures` for an ellipsoid, else the
    sampled volume ratio only (the hull, or the intersection of the vertex barriers), with
    whether it is an estimate."""
    import numpy as np

    from lmisafe.model.hull_sets import hull_volume_estimate, intersection_volume_estimate

    bar = cert["barrier"]
    if "P" in bar:
        return dict(Certificate.of(cert).barrier_measures()), False
    vol_S = Certificate.of(cert).embedded_problem().safe_volume()
    if "W_pieces" in bar:
        Ws = [np.asarray(W, dtype=float) for W in bar["W_pieces"]]
        if Ws[0].ndim != 2:  # hull-vertex: B(alpha) varies, no one set to measure here
            return {}, False
        est, _err = hull_volume_estimate(Ws)
    elif "W_vertices" in bar:
        Ps = [np.linalg.inv(np.asarray(W, dtype=float)) for W in bar["W_vertices"]]
        est, _err = intersection_volume_estimate(Ps)
    else:
        return {}, False
    return {"volume_ratio": est / vol_S}, True


def _with_objective(problem: Problem, objective: str) -> Problem:
    return problem.with_changes(design=replace(problem.design, objective=objective))


def compare(
    problem: Problem,
    objective: str | None = None,
    *,
    bound: bool = False,
    grids: tuple[int, ...] = (101, 201),
) -> list[CompareRow]:
    """Run every variant of ``problem`` (see the module docstring).

    Parameters
    ----------
    problem : Problem
    objective : str, optional
        Objective of the main runs (default: the problem's, ``max-trace`` in the examples).
    bound : bool
        Also bound each row's largest-h gain from above (a witness search,
        :func:`lmisafe.studies.bounds.gain_bound`) and, for the saturated rows, any controller
        (the viability kernel on ``grids``, when the problem is within its limits and the
        viability extra is installed).
    """
    import cvxpy  # noqa: F401  (its import time stays out of the first row's timing)

    from lmisafe.studies.design import design

    if not supported(get_method(problem.method)):
        names = [m.name for m in all_methods() if supported(m)]
        raise InputError(
            "",
            source=problem.source,
            field="design.method",
            expected="one of " + ", ".join(names) + " for compare",
            found=repr(problem.method),
        )
    objective = objective or problem.design.objective
    rows = []
    any_h: list[float | None] = []
    for label, pr in _variants(problem) + _alternatives(problem):
        method = get_method(pr.method)
        main = _with_objective(pr, objective)
        row = CompareRow(
            label,
            main.method,
            main.formulation,
            "auto" if main.design.sigma1_auto else main.design.sigma1,
            objective,
            "",
            alpha="time-varying" if method.alpha_varying else "constant",
            pieces=main.design.pieces,
        )
        cert = None
        if objective in method.objectives:
            t0 = time.perf_counter()
            res = design(main)
            row.time = time.perf_counter() - t0
            row.status, row.message, cert = res.status, res.message, res.certificate
        else:
            row.status, row.message = "n/a", f"{main.method} has no objective {objective}"
        if main.design.formulation == "exact":
            row.sigma1 = None
        if cert is not None:
            m, row.volume_estimated = _measures(cert)
            row.trace_W, row.trace_B = m.get("trace_W"), m.get("trace_B")
            row.logdet_B, row.volume_ratio = m.get("logdet_B"), m.get("volume_ratio")
            if main.design.sigma1_auto:
                row.sigma1 = cert["search"]["sigma1"]
        if objective == "max-h":
            elapsed = row.time
            row.largest_h = float(cert["problem"]["initial"]["h"]) if cert else None
            row.largest_h_status, row.time_largest_h = res.status, elapsed
        else:
            t0 = time.perf_counter()
            hres = design(_with_objective(pr, "max-h"))
            row.time_largest_h = time.perf_counter() - t0
            row.largest_h_status = hres.status
            if hres.certificate is not None:
                row.largest_h = float(hres.certificate["problem"]["initial"]["h"])
        if bound:
            h_cert = cert if objective == "max-h" else hres.certificate
            row.h_upper = _gain_upper(h_cert)
            if pr.saturated:  # one kernel per problem: the saturated rows share it
                if not any_h:
                    any_h.append(_any_controller(pr, grids))
                row.h_any = any_h[0]
        rows.append(row)
    return rows


def _gain_upper(cert: dict[str, Any] | None) -> float | None:
    """The witness search's h_upper for a verified certificate's gain, or None."""
    if cert is None:
        return None
    from lmisafe.checking.certificate import Certificate
    from lmisafe.studies.bounds import gain_bound, gain_from_certificate

    src = gain_from_certificate(Certificate.of(cert))
    if src.K is None or src.problem.time.sampled:
        return None
    return gain_bound(src.problem, src.K, varying_alpha=src.varying_alpha).h_upper


def _any_controller(problem: Problem, grids: tuple[int, ...]) -> float | None:
    """The viability kernel's h for the problem, or None when it is outside the grid's
    limits or the extra is not installed."""
    from lmisafe.studies.viability import any_controller_bound, check_supported

    try:
        check_supported(problem)
        return any_controller_bound(problem, grids).h
    except InputError:
        return None


def _fmt(x: float | None, digits: int = 4) -> str:
    return "—" if x is None else f"{x:.{digits}g}"


def table_rows(rows: list[CompareRow]) -> tuple[list[str], list[list[str]]]:
    """Header and cells of the comparison table (shared by the rich and markdown output)."""
    header = [
        "method",
        "formulation",
        "σ1",
        "status",
        "tr (P/p)⁻¹",
        "log det (P/p)⁻¹",
        "largest h",
        "vol B / vol S",
        "time (s)",
        "time h (s)",
        "α certified",
    ]
    bounded = any(r.h_upper is not None or r.h_any is not None for r in rows)
    if bounded:
        header += ["K falsified at", "any controller"]
    cells = []
    for r in rows:
        if r.sigma1 is None:
            s1 = "—"
        elif r.formulation == "paper" and r.variant.endswith("auto"):
            s1 = "auto" if isinstance(r.sigma1, str) else f"auto: {r.sigma1:.3g}"
        else:
            s1 = f"{r.sigma1:g}" if not isinstance(r.sigma1, str) else r.sigma1
        cells.append(
            [
                r.method + (f" (J = {r.pieces})" if r.pieces != 1 else ""),
                r.formulation,
                s1,
                r.status,
                _fmt(r.trace_B),
                _fmt(r.logdet_B),
                _fmt(r.largest_h),
                ("≈" if r.volume_estimated and r.volume_ratio is not None else "")
                + _fmt(r.volume_ratio, 3),
                f"{r.time:.2f}",
                f"{r.time_largest_h:.2f}",
                r.alpha,
            ]
            + ([_fmt(r.h_upper), _fmt(r.h_any)] if bounded else [])
        )
    return header, cells


def to_markdown(rows: list[CompareRow], title: str = "") -> str:
    """The comparison as a GitHub markdown table."""
    header, cells = table_rows(rows)
    lines = [f"**{title}**", ""] if title else []
    lines.append("| " + " | ".join(header) + " |")
    lines.append("| " + " | ".join("---" for _ in header) + " |")
    lines += ["| " + " | ".join(c) + " |" for c in cells]
    return "\n".join(lines) + "\n"
