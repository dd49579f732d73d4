"""The ``design`` command itself, Typer-free: the fast entry path and the Typer app both call
:func:`run_design` (one implementation, two ways in), as they call
:func:`lmisafe.cli.verify_cmd.run_verify` for ``verify``.

Why a Typer-free path for ``design`` too: a shell loop over h pays the process start per
value, and Typer's import and per-option coercion (pydantic) cost about 0.15 s of a 0.9 s
design of Example 2, against 0.65 s for ``import cvxpy`` alone (issue 26, measured with
``-X importtime`` and cProfile; ``bench/bench_suite.py --sections startup``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from lmisafe.cli.output import emit_json
from lmisafe.errors import InputError, LmisafeError
from lmisafe.status import INTERRUPTED, Status

if TYPE_CHECKING:
    from rich.console import Console

__all__ = [
    "error_code",
    "overrides_from",
    "print_problem_diagnostics",
    "run_design",
    "run_design_guarded",
    "stderr_console",
]

_CONSOLES: dict[str, Console] = {}


def stderr_console() -> Console:
    """The messages' console (stderr), made on first use (rich costs an import)."""
    if "err" not in _CONSOLES:
        from rich.console import Console

        _CONSOLES["err"] = Console(stderr=True, highlight=False, soft_wrap=True)
    return _CONSOLES["err"]


def out_console() -> Console:
    from rich.console import Console

    return Console(highlight=False, soft_wrap=True)


def _escape(text: str) -> str:
    from rich.markup import escape

    return escape(text)


def error_code(e: BaseException, json_out: bool = False) -> int:
    """The one map from an exception to a message on stderr (and, with ``json_out``, one
    JSON object on stdout) and an exit code: never a traceback for bad input; an unexpected
    error is exit 3, its traceback only with LMISAFE_DEBUG=1 (then re-raised)."""
    err = stderr_console()
    if isinstance(e, LmisafeError):
        err.print(f"[red]error:[/] {_escape(str(e))}", markup=True)
        if json_out:  # --json: stdout still carries one JSON object, whatever happened
            payload: dict[str, Any] = {
                "status": Status.FAILED,
                "exit_code": e.exit_code,
                "message": str(e),
            }
            if isinstance(e, InputError):
                payload.update(
                    status=Status.BAD_INPUT,
                    source=e.source,
                    field=e.field,
                    expected=e.expected,
                    found=e.found,
                )
            emit_json(payload)
        return e.exit_code
    if isinstance(e, KeyboardInterrupt):
        err.print("interrupted")
        return INTERRUPTED
    if os.environ.get("LMISAFE_DEBUG"):
        raise e
    err.print(
        f"[red]internal error:[/] {type(e).__name__}: {e} (set LMISAFE_DEBUG=1 for the traceback)"
    )
    if json_out:  # one JSON object whatever happens
        emit_json(
            {
                "status": Status.FAILED,
                "exit_code": Status.FAILED.exit_code,
                "message": f"internal error: {type(e).__name__}: {e}",
            }
        )
    return Status.FAILED.exit_code


def print_problem_diagnostics(problem: Any, quiet: bool = False) -> None:
    """A loaded problem's warnings (always, even with --quiet: they qualify the result): its
    coverage warnings and its method's (:meth:`lmisafe.methods.Method.warnings`, e.g. the
    sigma1 trap); and its notes (unless quiet).  On stderr only (``--json`` keeps stdout to
    its one JSON object)."""
    from lmisafe.methods import get_method

    warnings = list(problem.warnings) + get_method(problem.method).warnings(problem)
    if not warnings and (quiet or not problem.notes):
        return
    err = stderr_console()
    for w in warnings:
        err.print(f"[yellow]warning:[/] {_escape(problem.source)}: {_escape(w)}", markup=True)
    if not quiet:
        for n in problem.notes:
            err.print(f"note: {_escape(problem.source)}: {_escape(n)}", markup=True)


def overrides_from(sets: list[str] | None, **named: str | None) -> list[str]:
    extra = [f"{path}={value}" for path, value in named.items() if value is not None]
    return list(sets or []) + extra


def run_design(
    file: Path,
    *,
    out: Path | None = None,
    json_out: bool = False,
    quiet: bool = False,
    sets: list[str] | None = None,
    method: str | None = None,
    objective: str | None = None,
    solver: str | None = None,
    strict: bool = False,
    explain: bool = False,
    bound: bool = False,
) -> int:
    """The ``design`` command: load, design, verify, report (with ``bound``, the bracket of
    :func:`lmisafe.cli.bound_cmd.compute_bracket` beside it); returns the exit code (0
    feasible and verified, 1 infeasible, 2 bad input, 3 solver failure).  Errors raise (the
    caller maps them with :func:`error_code`)."""
    from lmisafe.checking.certificate import Certificate, check_output_dir
    from lmisafe.methods import IGNORES, USES, all_methods, get_method
    from lmisafe.methods.loading import load_problem
    from lmisafe.studies.design import design as design_problem

    ov = overrides_from(
        sets, **{"design.method": method, "design.objective": objective, "solver.name": solver}
    )
    if out is not None:
        check_output_dir(out)  # before any work: a bad --out is exit 2, not exit 3 later
        if out.resolve() == file.resolve():
            raise InputError(
                "",
                source=str(file),
                field="--out",
                expected="a certificate file other than the problem file",
                found=str(out),
            )
    problem = load_problem(file, ov, strict=strict)
    print_problem_diagnostics(problem, quiet)
    chosen = get_method(problem.method)
    if problem.saturated and chosen.saturation == IGNORES:
        users = " / ".join(m.name for m in all_methods() if m.saturation == USES)
        stderr_console().print(
            f"warning: {problem.method} is for the unsaturated loop u = Kx; the "
            f"saturation limits are not used ({users} use them), and the certificate's "
            "problem has no saturation section: it certifies u = Kx only"
        )
    result = design_problem(problem)
    proof = result.infeasibility  # a Farkas certificate: written like a certificate
    if out is not None:  # before --explain's searches: the answer is kept whatever follows
        if result.feasible and result.certificate is not None:
            Certificate.of(result.certificate).write(out)
        elif proof is not None:
            Certificate.of(proof).write(out)
    why = None
    if explain:
        from lmisafe.studies.explain import explain as run_explain

        why = run_explain(problem, result.feasible)
    bracket = None
    if bound:
        from lmisafe.cli import bound_cmd
        from lmisafe.studies.bounds import gain_from_certificate, gain_from_problem

        if result.feasible and result.certificate is not None:
            src = gain_from_certificate(Certificate.of(result.certificate))
        else:
            src = gain_from_problem(problem)
        bracket = bound_cmd.compute_bracket(
            src, any_controller="auto", grids=bound_cmd.DEFAULT_GRIDS
        )[0]
    if not result.feasible or result.certificate is None:
        if json_out:
            payload: dict[str, Any] = {
                "status": result.status,
                "message": result.message,
                "attempts": [a.to_dict() for a in result.attempts],
            }
            if proof is not None:
                payload["infeasibility"] = {
                    k: proof["farkas"][k] for k in ("claim", "radius", "bounded")
                } | {"written_to": str(out) if out is not None else None}
            if why is not None:
                payload["explain"] = why.to_dict()
            if bracket is not None:
                payload["bound"] = bracket
            emit_json(payload)
        if not quiet or result.status.exit_code == Status.FAILED.exit_code:
            stderr_console().print(f"{problem.name}: {result.message}")
        if why is not None and not json_out:
            from lmisafe.cli.report import print_explanation

            print_explanation(out_console(), why)
        elif not quiet and not json_out:
            stderr_console().print("(--explain says how far I, S and u_max must move to certify)")
        if bracket is not None and not json_out:
            print_bracket(bracket)
        if proof is not None and out is not None and not quiet:
            stderr_console().print(
                f"infeasibility certificate written to {out}: a proof that no barrier exists "
                "(lmisafe verify checks it), not a barrier certificate; it holds no controller "
                "to simulate or plot"
            )
        return result.return_code
    cert = result.certificate
    if json_out:  # the certificate, with the status key of every --json answer first
        from lmisafe.checking.readout import try_readout

        ro = try_readout(cert)
        emit_json(
            {"status": Status.FEASIBLE, **cert}
            | ({"readout": ro.to_dict()} if ro is not None else {})
            | ({"explain": why.to_dict()} if why is not None else {})
            | ({"bound": bracket} if bracket is not None else {})
        )
    elif not quiet:
        from lmisafe.cli.report import print_design

        assert result.report is not None
        print_design(out_console(), cert, result.report, get_method(cert["method"]).title)
        if why is not None:
            from lmisafe.cli.report import print_explanation

            print_explanation(out_console(), why)
        if bracket is not None:
            print_bracket(bracket)
        if out is not None:
            stderr_console().print(f"certificate written to {out}")
    return 0


def print_bracket(doc: dict[str, Any]) -> None:
    """The bracket line (certified | this K falsified at | any controller) and the reasons
    for the parts left out."""
    from lmisafe.cli.bound_cmd import format_bracket

    con = out_console()
    con.print(f"bound: {format_bracket(doc)}", markup=False)
    for key, why in doc.get("reasons", {}).items():
        con.print(f"  {key}: {why}", markup=False)


def run_design_guarded(file: Path, **options: Any) -> int:
    """:func:`run_design` with its errors mapped to exit codes (the fast entry path)."""
    try:
        return run_design(file, **options)
    except (Exception, KeyboardInterrupt) as e:
        return error_code(e, bool(options.get("json_out")))
