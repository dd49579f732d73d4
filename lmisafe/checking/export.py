"""A certificate's numbers for other tools: a MATLAB ``.mat`` file (scipy.io) and LaTeX
``bmatrix`` blocks for a paper (``lmisafe export``).

Conventions.  MATLAB variables are the certificate's field names (``K``, ``P``, ``p``,
``G``, ``T``, ``W``...; a name used by two sections is prefixed with its section, e.g.
``variables_G_slack``); a per-vertex list of matrices (``P_vertices``, the system's ``A``
and ``B``) becomes an n x m x N array, ``X(:, :, i)`` the i-th vertex, as MATLAB's polytopic
tools store them; the problem's sets as ``H``, ``h``, ``S``, ``s`` (boxes, points and faces as
``initial_box``, ``initial_vertices``, ``safe_box``, ``safe_F``, ``safe_g``), ``u_max``; the method,
formulation and the states' and inputs' names as strings and cell arrays.  Nothing here
verifies: the CLI verifies before it exports.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = [
    "latex_matrix",
    "rounded_certificate",
    "to_latex",
    "to_mat_dict",
    "verified_digits",
    "write_mat",
]

SECTIONS = ("controller", "barrier", "multipliers", "variables")


def _array(value: Any) -> np.ndarray | None:
    """A number, a matrix, or a list of equal-shape matrices (stacked on a third axis)."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    if a.ndim >= 3:  # [vertex][row][col] -> row x col x vertex (MATLAB's X(:, :, i)), and
        # [piece][vertex][row][col] -> row x col x piece x vertex
        lead = list(range(a.ndim - 2))
        return np.moveaxis(a, lead, [k + 2 for k in lead])
    return a


def to_mat_dict(cert: Mapping[str, Any]) -> dict[str, Any]:
    """The certificate's numbers as MATLAB variables (see the module docstring)."""
    out: dict[str, Any] = {}
    seen: dict[str, str] = {}
    for section in SECTIONS:
        for key, value in (cert.get(section) or {}).items():
            arr = _array(value)
            if arr is None:
                continue
            name = key if key not in seen else f"{section}_{key}"
            seen[key] = section
            out[name] = arr
    prob = cert["problem"]
    verts = prob["system"]["vertices"]
    out["A"] = np.moveaxis(np.asarray([v["A"] for v in verts], dtype=float), 0, 2)
    out["B"] = np.moveaxis(np.asarray([v["B"] for v in verts], dtype=float), 0, 2)
    # the sets: ellipsoids as H, h, S, s; boxes, points and faces (issue 27) under their
    # section's name (initial_vertices: one point per row), as lmisafe.model.matfile reads them
    initial, safe = prob["initial"], prob.get("safe") or {}
    out["h"] = float(initial["h"])
    for key, name in (("H", "H"), ("box", "initial_box"), ("vertices", "initial_vertices")):
        if key in initial:
            out[name] = np.asarray(initial[key], dtype=float)
    if "S" in safe:
        out["S"] = np.asarray(safe["S"], dtype=float)
        out["s"] = float(safe.get("s", 1.0))
    if "box" in safe:
        out["safe_box"] = np.asarray(safe["box"], dtype=float)
    if "halfspaces" in safe:
        out["safe_F"] = np.asarray(safe["halfspaces"]["F"], dtype=float)
        out["safe_g"] = np.asarray(safe["halfspaces"]["g"], dtype=float)
    if prob.get("saturation"):
        out["u_max"] = np.asarray(prob["saturation"]["u_max"], dtype=float)
    out.update(loop_matrices(cert))
    out["method"] = str(cert.get("method", ""))
    out["formulation"] = str(cert.get("formulation", "paper"))
    for key in ("states", "inputs"):
        if prob.get(key):
            names = np.empty(len(prob[key]), dtype=object)
            names[:] = [sig if isinstance(sig, str) else sig["name"] for sig in prob[key]]
            out[f"{key}_names"] = names
    time_model = prob.get("time") or {}
    out["time_kind"] = str(time_model.get("kind", "continuous"))
    if time_model.get("step") is not None:
        out["time_step"] = float(time_model["step"])
    return out


def loop_matrices(cert: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The controller as implemented (:mod:`lmisafe.model.loop`): the measured output ``C``,
    a dynamic controller's ``Ac``, ``Bc``, ``Cc``, ``Dc`` and the anti-windup gain ``Ec``
    (the certificate's designed ``controller.E_aw = [0; Ec]``, or the problem's given one);
    empty for full-state feedback."""
    prob = cert["problem"]
    out: dict[str, np.ndarray] = {}
    if prob.get("output"):
        out["C"] = np.asarray(prob["output"]["C"], dtype=float)
    dyn = (prob.get("controller") or {}).get("dynamic")
    if dyn:
        for key in ("Ac", "Bc", "Cc", "Dc"):
            if dyn.get(key) is not None:
                out[key] = np.asarray(dyn[key], dtype=float)
        given = (prob.get("anti_windup") or {}).get("Ec")
        # the designed gain (verify checks E_aw only when the problem asks for one)
        E = (cert.get("controller") or {}).get("E_aw") if given == "design" else None
        if E is not None:
            n = len(prob["system"]["vertices"][0]["A"])
            out["Ec"] = np.asarray(E, dtype=float)[n:, :]
        elif given is not None and not isinstance(given, str):
            out["Ec"] = np.asarray(given, dtype=float)
    return out


def write_mat(cert: Mapping[str, Any], path: str) -> None:
    """Write :func:`to_mat_dict` to ``path`` atomically (MATLAB 5 format, scipy.io)."""
    import scipy.io

    from lmisafe.checking.certificate import atomic_write

    data = to_mat_dict(cert)
    atomic_write(path, lambda fh: scipy.io.savemat(fh, data, oned_as="column"))


#: Significant digits of a scalar (a level such as p = 0.999999 must not print as 1).
SCALAR_DIGITS = 8


def latex_matrix(M: Any, digits: int = 4) -> str:
    """One ``bmatrix`` with ``digits`` significant digits (a scalar: the number, with at
    least :data:`SCALAR_DIGITS`)."""
    a = np.asarray(M, dtype=float)
    if a.ndim == 0:
        return _num(float(a), max(digits, SCALAR_DIGITS))
    a = np.atleast_2d(a)
    rows = [" & ".join(_num(float(x), digits) for x in row) for row in a]
    return "\\begin{bmatrix}\n" + " \\\\\n".join(rows) + "\n\\end{bmatrix}"


def _num(x: float, digits: int) -> str:
    """``x`` to ``digits`` significant digits (0: the shortest decimal that is ``x``)."""
    text = repr(float(x)) if digits == 0 else f"{x:.{digits}g}"
    if "e" in text:
        mant, exp = text.split("e")
        return f"{mant} \\times 10^{{{int(exp)}}}"
    return text


def to_latex(cert: Mapping[str, Any], digits: int = 4) -> str:
    """K, the barrier (P, p or the vertex P_i), G and T as LaTeX display equations."""
    lines = [
        f"% lmisafe certificate: method {cert.get('method')}, "
        f"formulation {cert.get('formulation', 'paper')}; numbers to {digits} digits"
    ]

    def eq(name: str, value: Any) -> None:
        lines.append(f"\\[ {name} = {latex_matrix(value, digits)} \\]")

    ctl = cert.get("controller") or {}
    bar = cert.get("barrier") or {}
    mult = cert.get("multipliers") or {}
    composite = "F_pieces" in ctl  # hull-composite: the law's gains, no K (a stray one
    for k, Fk in enumerate(ctl.get("F_pieces") or []):  # is not checked, not printed)
        eq(f"F_{{{k + 1}}}", Fk)
    if "K" in ctl and not composite:  # a given gain is data: printed as it is
        given = _given_gain(cert)
        lines.append(f"\\[ K = {latex_matrix(ctl['K'], 0 if given else digits)} \\]")
    for name, value in loop_matrices(cert).items():
        eq(f"{name[0]}_{{{name[1:]}}}" if len(name) > 1 else name, value)
    # only numbers verify checks: where a method's barrier is W_vertices (dt-dilated,
    # pd-dilated), its P_vertices and G are informational copies, and are not printed
    dilated = "W_vertices" in bar
    if "P" in bar and not dilated:
        eq("P", bar["P"])
    if dilated:
        for i, Wi in enumerate(bar["W_vertices"]):
            eq(f"W_{{{i + 1}}}", Wi)
    else:
        for i, Pi in enumerate(bar.get("P_vertices") or []):
            eq(f"P_{{{i + 1}}}", Pi)
    if "p" in bar:
        eq("p", bar["p"])
    if "G" in mult and not dilated:
        eq("G", mult["G"])
    if dilated and "Z" in mult:
        eq("Z", mult["Z"])
    for k, Wk in enumerate(bar.get("W_pieces") or []):
        if np.asarray(Wk).ndim == 2:  # a hull's pieces (per vertex: in the .mat file only)
            eq(f"W_{{{k + 1}}}", Wk)
    if composite and "lambda" in mult:  # the per-pair multipliers lambda_kj
        eq("\\Lambda", mult["lambda"])
    for i, Gi in enumerate(mult.get("G_vertices") or []):
        eq(f"G_{{{i + 1}}}", Gi)
    if "T" in mult:
        eq("T", mult["T"])
    return "\n".join(lines) + "\n"


def _round(x: Any, digits: int) -> Any:
    if isinstance(x, list):
        return [_round(y, digits) for y in x]
    if isinstance(x, int | float) and not isinstance(x, bool):
        return float(f"{float(x):.{digits}g}")
    return x


def rounded_certificate(cert: Mapping[str, Any], digits: int) -> dict[str, Any]:
    """The certificate with every number its conditions read (the method's fields) rounded
    as :func:`to_latex` prints them: matrices to ``digits`` significant digits, scalars to
    at least :data:`SCALAR_DIGITS`.  A given controller (problem P1) is data and is kept
    (and printed as it is); the gain radius is dropped (it was derived for the unrounded
    numbers and is not printed)."""
    import copy

    from lmisafe.methods import GIVEN, get_method

    method = get_method(str(cert.get("method")))
    doc = copy.deepcopy(dict(cert))
    doc.pop("gain_radius", None)
    for fld in method.fields_for(str(cert.get("formulation", "paper"))).values():
        sec, _, key = fld.path.partition(".")
        if sec == "controller" and method.gain == GIVEN:
            continue  # a given controller is the problem's data, not a result
        part = doc.get(sec)
        if isinstance(part, dict) and key in part:
            d = max(digits, SCALAR_DIGITS) if fld.shape == () else digits
            part[key] = _round(part[key], d)
    return doc


def _given_gain(cert: Mapping[str, Any]) -> bool:
    from lmisafe.errors import InputError
    from lmisafe.methods import GIVEN, get_method

    try:
        return get_method(str(cert.get("method"))).gain == GIVEN
    except InputError:
        return False


def verified_digits(
    cert: Mapping[str, Any], digits: int, verify: Any
) -> tuple[int, dict[str, Any] | None, Any]:
    """The fewest digits, from ``digits`` up to 17, whose :func:`rounded_certificate`
    ``verify`` accepts: (digits, the rounded certificate, its report); (17, None, the last
    report) when none is (17 digits are the stored numbers themselves, so only an
    unverifiable certificate gets there)."""
    report = None
    for d in range(digits, 18):
        doc = rounded_certificate(cert, d)
        report = verify(doc)
        if report.valid:
            return d, doc, report
    return 17, None, report
