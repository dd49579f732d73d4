"""The ``bound`` command: how far from the truth a certificate is (lmisafe.studies.bounds,
lmisafe.studies.viability); reading, printing and writing only."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from lmisafe.errors import InputError

__all__ = ["compute_bracket", "format_bracket", "parse_grids", "read_witness", "run_bound"]

#: The HJ grids of ``design --bound`` (as ``bound --any-controller``'s default ``--grids``).
DEFAULT_GRIDS = (101, 201)


def compute_bracket(
    src: Any,
    *,
    any_controller: bool | str,
    grids: tuple[int, ...] = DEFAULT_GRIDS,
    t_final: float = 20.0,
    seed: int = 0,
) -> tuple[dict[str, Any], Any]:
    """The ``bound --json`` document for a gain source
    (:class:`lmisafe.studies.bounds.GainSource`) and the gain bound: the witness search when
    there is a gain, the viability kernel when ``any_controller`` is true, or ``"auto"``:
    when the problem is within the grid's limits and the viability extra is installed (else
    ``null`` with the reason)."""
    from lmisafe.studies.bounds import bound_document, gain_bound

    reasons = {f"gain.{k}" if k != "gain" else k: v for k, v in src.reasons.items()}
    if any_controller is True:  # asked: refuse before any work (exit 2)
        from lmisafe.studies.viability import check_supported

        check_supported(src.problem)
    gain = None
    if src.K is not None:
        if src.problem.time.sampled:
            reasons["gain"] = "sampled-data problems: the witness search is not implemented"
        else:
            gain = gain_bound(
                src.problem,
                src.K,
                h_certified=src.h_certified,
                varying_alpha=src.varying_alpha,
                t_final=t_final,
                seed=seed,
            )
    any_doc = None
    if any_controller:
        from lmisafe.studies.viability import any_controller_bound, check_supported

        try:
            if any_controller == "auto":
                check_supported(src.problem)
            any_doc = any_controller_bound(src.problem, grids).to_dict()
        except InputError as e:
            if any_controller != "auto":
                raise
            reasons["any_controller"] = str(e)
    else:
        reasons["any_controller"] = "not asked (--any-controller)"
    return bound_document(gain, any_doc, reasons), gain


def parse_grids(text: str) -> tuple[int, ...]:
    """``--grids 101,201``: grid points per axis of each HJ grid (two or more, increasing)."""
    try:
        grids = tuple(int(v) for v in text.split(","))
    except ValueError:
        grids = ()
    if len(grids) < 2 or any(g < 11 for g in grids) or list(grids) != sorted(set(grids)):
        raise InputError(
            "",
            source="bound",
            field="--grids",
            expected="two or more increasing integers >= 11, e.g. 101,201",
            found=repr(text),
        )
    return grids


def read_witness(path: Path) -> Any:
    """A witness file (``bound --witness``): its problem and the witness."""
    from lmisafe.studies.bounds import witness_from_dict

    return witness_from_dict(_read_json(path), str(path))


def _read_json(path: Path) -> Any:
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as e:
        raise InputError("", source=str(path), expected="a readable file", found=str(e)) from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InputError("", source=str(path), expected="JSON", found=str(e)) from None


def read_kernel(path: Path, n_x: int) -> tuple[np.ndarray, str]:
    """The viability kernel's outline in a ``bound --any-controller --json`` document, with
    its legend label (InputError naming the field otherwise, exit 2)."""
    doc = _read_json(path)
    anyc = doc.get("any_controller") if isinstance(doc, dict) else None
    outline = anyc.get("outline") if isinstance(anyc, dict) else None
    if n_x != 2 or not isinstance(anyc, dict) or not isinstance(outline, list) or len(outline) < 3:
        raise InputError(
            "",
            source=str(path),
            field="any_controller.outline",
            expected="the kernel's outline of a two-state problem (lmisafe bound CERT "
            "--any-controller --json)",
            found="none" if outline is None else f"{n_x} states",
        )
    pts = np.asarray(outline, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise InputError(
            "",
            source=str(path),
            field="any_controller.outline",
            expected="a list of finite [x1, x2] points",
            found=f"an array of shape {pts.shape}",
        )
    g = anyc.get("grids") or [{}]
    per_axis = g[-1].get("points", "?") if isinstance(g[-1], dict) else "?"
    h = anyc.get("h")
    hs = f"h ≈ {h:.4g}, " if isinstance(h, int | float) else ""
    return pts, f"viability kernel (any controller, {hs}{per_axis}² grid)"


def format_bracket(doc: dict[str, Any]) -> str:
    """certified 0.6926 | this K falsified at 0.7836 | any controller ≈ 0.7835."""
    parts = []
    g = doc.get("gain") or {}
    reasons = doc.get("reasons", {})
    hc = g.get("h_certified")
    parts.append(f"certified {hc:.6g}" if hc is not None else "certified -")
    hu = g.get("h_upper")
    w = g.get("witness") or {}
    what = "this law" if "F_pieces" in (w.get("controller") or {}) else "this K"
    if hu is not None:
        parts.append(f"{what} falsified at {hu:.6g}")
    elif g:
        parts.append(f"this K not falsified up to h_S = {g['h_geometric']:.6g}")
    else:
        parts.append("no gain")
    a = doc.get("any_controller")
    if a is not None:
        parts.append(f"any controller ≈ {a['h']:.6g}")
    elif "any_controller" in reasons:
        parts.append("any controller: -")
    return " | ".join(parts)


def run_bound(
    file: Path,
    *,
    witness_out: Path | None,
    any_controller: bool,
    grids: str,
    t_final: float,
    seed: int,
    sets: list[str] | None,
    json_out: bool,
    quiet: bool,
    err: Any,
    con: Any,
) -> int:
    """Read a certificate (.json) or a problem (YAML), bound its gain and, when asked, any
    controller; print or emit JSON; write the witness.  Returns the exit code (0: ran)."""
    from lmisafe.checking.certificate import (
        Certificate,
        atomic_write_text,
        certificate_to_json,
        check_output_dir,
    )
    from lmisafe.cli.output import emit_json
    from lmisafe.studies.bounds import gain_from_certificate, gain_from_problem

    grid_sizes = parse_grids(grids) if any_controller else ()
    if witness_out is not None:
        check_output_dir(witness_out, "--witness")
    if Path(file).suffix.lower() == ".json":
        if sets:
            raise InputError(
                "",
                source=str(file),
                field="--set",
                expected="a problem file (a certificate is bounded as written)",
                found="a certificate",
            )
        src = gain_from_certificate(Certificate.read(file))
    else:
        from lmisafe.methods.loading import load_problem

        src = gain_from_problem(load_problem(file, list(sets or [])))
    doc, gain = compute_bracket(
        src,
        any_controller=any_controller,
        grids=grid_sizes,
        t_final=t_final,
        seed=seed,
    )
    reasons = doc["reasons"]
    if witness_out is not None:
        if gain is None or gain.witness is None:
            reasons_text = reasons.get("gain.h_upper") or reasons.get("gain", "")
            err.print(f"{file}: no witness to write ({reasons_text})")
        else:
            atomic_write_text(witness_out, certificate_to_json(gain.witness.to_dict()))
            if not quiet:
                err.print(f"witness written to {witness_out}")
    if json_out:
        emit_json(doc)
    elif not quiet:
        con.print(format_bracket(doc), markup=False)
        for k, v in doc["reasons"].items():
            con.print(f"  {k}: {v}", markup=False)
        a = doc.get("any_controller")
        if a is not None:
            con.print(f"  any controller: {a['note']}", markup=False)
    return 0


def replay_witness(
    path: Path, *, out: Path | None, json_out: bool, quiet: bool, err: Any, con: Any
) -> int:
    """``simulate --witness FILE``: the witness replayed at every tolerance of
    :data:`lmisafe.studies.bounds.TOLERANCES`; exit 1 when it leaves S (as a simulation
    whose run left S), 0 when a replay stays in S (the witness does not hold)."""
    from lmisafe.checking.certificate import atomic_write_text, certificate_to_json
    from lmisafe.cli.output import emit_json
    from lmisafe.studies.bounds import replays

    prob, w = read_witness(path)
    reps = replays(prob, w.K, w)
    leaves = all(r.leaves for r in reps)
    doc = {
        "witness": str(path),
        "h": w.h,
        "x0": w.x0,
        "leaves_safe_set": leaves,
        "replays": [r.to_dict() for r in reps],
    }
    if out is not None:
        atomic_write_text(out, certificate_to_json(doc))
    if json_out:
        emit_json(doc)
    elif not quiet:
        for r in reps:
            tol = "exact iteration" if r.rtol is None else f"rtol {r.rtol:g}, atol {r.atol:g}"
            t_exit = "-" if r.t_exit is None else f"{r.t_exit:.6g}"
            con.print(
                f"{tol}: max x'Sx/s = {r.max_level:.9g}, first exit at t = {t_exit}",
                markup=False,
            )
    verdict = "leaves S" if leaves else "does not leave S at every tolerance"
    err.print(f"{path}: the witness from x0 on ∂I(h = {w.h:.6g}) {verdict}")
    return 1 if leaves else 0
