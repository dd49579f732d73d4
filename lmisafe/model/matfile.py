"""Problems from MATLAB: a ``.mat`` file holding the variables that ``lmisafe export --mat``
writes (:func:`lmisafe.checking.export.to_mat_dict`), read back as the raw problem mapping of
a problem file (``lmisafe import --mat``).

Variables read (every other one, e.g. a certificate's ``P`` or ``G``, is ignored):

========================  =================================================================
``A``, ``B``              the vertices (A_i, B_i) of the polytope (1): ``A(:, :, i)`` is
                          n x n, ``B(:, :, i)`` n x m; a 2-D ``A`` and ``B`` is one vertex
                          (a nominal system, Remark 4).  Required.
``h``                     the level of I (I = E(H, h), or the box / polytope scaled by
                          sqrt(h)).  Required.
``H``                     the shape of I = E(H, h) (n x n; default the identity).
``initial_box``,          I as a box |x_k| <= b_k, or the convex hull of points (one per
``initial_vertices``      row), instead of ``H``.
``S``, ``s``              the safe set S = E(S, s) (``s`` defaults to 1).
``safe_box``,             faces of S: |x_k| <= b_k, F x <= g (with or instead of ``S``; with
``safe_F``, ``safe_g``    none of the three, S = E(I, s)).
``u_max``                 the actuator limits (one per input; absent: no saturation).
``K``                     a given gain (m x n), read only when asked (``gain=True``):
                          the problem is then the analysis of that gain (problem P1).
``C``                     what the plant measures, y = C x (``output.C``).
``Ac``, ``Bc``,           a given dynamic controller (``controller.dynamic``,
``Cc``, ``Dc``            :mod:`lmisafe.model.loop`).
``Ec``                    the anti-windup gain: with ``gain=True`` the given
                          ``anti_windup.Ec`` (the loop as implemented is analysed), else
                          ``anti_windup: {Ec: design}`` (a .mat file does not say whether
                          Ec was designed or given; the method does).
``states_names``,         cell arrays (or char rows) of the states' and inputs' names.
``inputs_names``
``time_kind``,            ``'continuous'`` (default), ``'discrete'`` or ``'sampled'``, and
``time_step``             the sampling period T.
``method``,               ``design.method`` and ``design.formulation`` (omitted with
``formulation``           ``gain=True``: the registry's default rule picks the analysis).
========================  =================================================================

The mapping goes through the same validation as a problem file
(:func:`lmisafe.model.loading.build_problem`), so a wrong shape is an exit-2 error naming the
``.mat`` file and the field.  Units of states and inputs, the objective and the solver
settings are not in the ``.mat`` format and are not restored.

References
----------
Lacerda, M. J. and Silva, L. F. P., *Safe control design for uncertain linear systems under
input saturation using Lyapunov barrier functions*: the polytope (1), the sets I and S.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from lmisafe.errors import InputError, describe
from lmisafe.model.problem import LIMITS

__all__ = ["mat_problem_dict", "read_mat", "read_mat_problem"]

#: Variables of the problem that a certificate's .mat file holds (see the module docstring).
PROBLEM_VARIABLES = (
    "A",
    "B",
    "H",
    "h",
    "initial_box",
    "initial_vertices",
    "S",
    "s",
    "safe_box",
    "safe_F",
    "safe_g",
    "u_max",
    "states_names",
    "inputs_names",
    "time_kind",
    "time_step",
    "method",
    "formulation",
    "C",
    "Ac",
    "Bc",
    "Cc",
    "Dc",
    "Ec",
)


def read_mat(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The variables of a MATLAB 5 / 7 ``.mat`` file (scipy.io.loadmat), size-limited like a
    problem file; InputError (exit 2) naming the file when it is not one."""
    import scipy.io

    src = str(path)
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise InputError("file not found", source=src) from None
    except OSError as e:
        raise InputError(f"cannot read the file ({e.strerror})", source=src) from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError("expected a regular .mat file", source=src)
    if st.st_size > LIMITS["file_bytes"]:
        raise InputError(
            f"file is {st.st_size} bytes, over the limit of {LIMITS['file_bytes']} bytes",
            source=src,
        )
    try:
        data = scipy.io.loadmat(src, squeeze_me=False, mat_dtype=False)
    except NotImplementedError:  # scipy reads v4 to v7; -v7.3 files are HDF5
        raise InputError(
            "a MATLAB -v7.3 (HDF5) file; save it with save(FILE, ..., '-v7')", source=src
        ) from None
    except Exception as e:  # scipy raises ValueError, TypeError, OSError... on bad bytes
        raise InputError(
            f"not a readable .mat file ({type(e).__name__}: {e})", source=src
        ) from None
    return {k: v for k, v in data.items() if not k.startswith("__")}


def _text(value: Any, src: str, fld: str) -> str:
    """A MATLAB char array (one row) as a str."""
    a = np.asarray(value)
    if a.dtype.kind == "U" and a.size <= 1:
        return str(a.reshape(-1)[0]) if a.size else ""
    raise InputError("", source=src, field=fld, expected="a string", found=_found(a))


def _names(value: Any, src: str, fld: str) -> list[str]:
    """A cell array of strings (or a char matrix, one name a row) as a list of str."""
    a = np.asarray(value)
    if a.dtype.kind == "U":  # a char matrix: one (blank-padded) name per row
        return [str(x).rstrip() for x in a.reshape(-1)]
    if a.dtype == object:
        return [_text(x, src, f"{fld}{{{i + 1}}}") for i, x in enumerate(a.reshape(-1, order="F"))]
    raise InputError("", source=src, field=fld, expected="a cell array of strings", found=_found(a))


def _real(value: Any, src: str, fld: str) -> np.ndarray:
    a = np.asarray(value)
    if a.dtype.kind not in "biuf" or a.dtype == np.bool_:
        raise InputError("", source=src, field=fld, expected="real numbers", found=_found(a))
    return a.astype(float)


def _scalar(value: Any, src: str, fld: str) -> float:
    a = _real(value, src, fld)
    if a.size != 1:
        raise InputError("", source=src, field=fld, expected="a number", found=_found(a))
    return float(a.reshape(-1)[0])


def _found(a: np.ndarray) -> str:
    if a.dtype == object:
        return f"a cell array of size {'x'.join(map(str, a.shape))}"
    if a.dtype.kind == "U":
        return f"the string {describe(str(a.reshape(-1)[0]) if a.size else '')}"
    return f"an array of size {'x'.join(map(str, a.shape))} ({a.dtype})"


def _vertices(value: Any, src: str, fld: str) -> list[list[list[float]]]:
    """``X(:, :, i)`` for every i (a 2-D X is one vertex) as nested lists."""
    a = _real(value, src, fld)
    if a.ndim == 2:
        return [a.tolist()]
    if a.ndim == 3:
        return [a[:, :, i].tolist() for i in range(a.shape[2])]
    raise InputError(
        "",
        source=src,
        field=fld,
        expected=f"a 3-D array {fld}(:, :, i), one page per vertex (or a 2-D matrix)",
        found=_found(a),
    )


def mat_problem_dict(
    variables: Mapping[str, Any],
    *,
    source: str = "<mat>",
    name: str | None = None,
    gain: bool = False,
) -> dict[str, Any]:
    """The raw problem mapping of the variables of a ``.mat`` file (the module docstring
    lists them); the inverse of :func:`lmisafe.checking.export.to_mat_dict` on the
    problem's fields.

    Parameters
    ----------
    variables : mapping
        The file's variables, as :func:`read_mat` returns them.
    source : str
        The file, for error messages.
    name : str, optional
        The problem's name (default: the file's stem).
    gain : bool
        Read the gains as given: ``K`` as ``controller.K`` (the analysis of that gain,
        problem P1; with a dynamic controller, ``Ec`` as the given ``anti_windup.Ec``), and
        leave the method to the registry's default rule.

    Raises
    ------
    InputError
        A required variable missing or of the wrong kind (exit 2), naming the file and the
        variable; shapes are checked by :func:`lmisafe.model.loading.build_problem`.
    """
    dynamic_given = "Ac" in variables
    for key in ("A", "B", "h") + (("K",) if gain and not dynamic_given else ()):
        if key not in variables:
            raise InputError(
                "",
                source=source,
                field=key,
                expected="a variable "
                + key
                + (" (the vertices as A(:, :, i))" if key == "A" else ""),
                found="none (variables: " + (", ".join(sorted(variables)) or "none") + ")",
            )
    A = _vertices(variables["A"], source, "A")
    B = _vertices(variables["B"], source, "B")
    if len(A) != len(B):
        raise InputError(
            "",
            source=source,
            field="B",
            expected=f"{len(A)} pages B(:, :, i), one per vertex of A",
            found=str(len(B)),
        )
    n = len(A[0])
    stem = Path(source).stem if source != "<mat>" else "imported"
    out: dict[str, Any] = {"name": name or stem}
    for key in ("states", "inputs"):
        if f"{key}_names" in variables:
            out[key] = _names(variables[f"{key}_names"], source, f"{key}_names")
    out["system"] = {"vertices": [{"A": a, "B": b} for a, b in zip(A, B, strict=True)]}
    kind = _text(variables["time_kind"], source, "time_kind") if "time_kind" in variables else ""
    if kind and kind != "continuous":
        out["time"] = {"kind": kind}
        if "time_step" in variables:
            out["time"]["step"] = _scalar(variables["time_step"], source, "time_step")
    if "u_max" in variables:
        out["saturation"] = {
            "u_max": _real(variables["u_max"], source, "u_max").reshape(-1).tolist()
        }
    eye = np.eye(n).tolist()

    def real(key: str) -> Any:
        return _real(variables[key], source, key)

    initial: dict[str, Any] = {}
    if "initial_box" in variables:
        initial["box"] = real("initial_box").reshape(-1).tolist()
    if "initial_vertices" in variables:
        initial["vertices"] = np.atleast_2d(real("initial_vertices")).tolist()
    if "H" in variables or not initial:
        initial["H"] = real("H").tolist() if "H" in variables else eye
    out["initial"] = initial | {"h": _scalar(variables["h"], source, "h")}
    safe: dict[str, Any] = {}
    if "safe_box" in variables:
        safe["box"] = real("safe_box").reshape(-1).tolist()
    if "safe_F" in variables or "safe_g" in variables:
        for key in ("safe_F", "safe_g"):
            if key not in variables:
                raise InputError(
                    "",
                    source=source,
                    field=key,
                    expected="safe_F and safe_g together",
                    found="only " + ("safe_g" if key == "safe_F" else "safe_F"),
                )
        F = np.atleast_2d(real("safe_F"))
        safe["halfspaces"] = {"F": F.tolist(), "g": real("safe_g").reshape(-1).tolist()}
    if "S" in variables or "s" in variables or not safe:
        safe["S"] = real("S").tolist() if "S" in variables else eye
        safe["s"] = _scalar(variables["s"], source, "s") if "s" in variables else 1.0
    out["safe"] = safe
    if "C" in variables:
        out["output"] = {"C": np.atleast_2d(real("C")).tolist()}
    dynamic = [key for key in ("Ac", "Bc", "Cc", "Dc") if key in variables]
    if dynamic:
        missing = [key for key in ("Ac", "Bc", "Cc", "Dc") if key not in variables]
        if missing:
            raise InputError(
                "",
                source=source,
                field=missing[0],
                expected="Ac, Bc, Cc and Dc together (a dynamic controller)",
                found="only " + ", ".join(dynamic),
            )
        out["controller"] = {"dynamic": {k: np.atleast_2d(real(k)).tolist() for k in dynamic}}
        if "Ec" in variables:
            Ec = np.atleast_2d(real("Ec")).tolist()
            out["anti_windup"] = {"Ec": Ec if gain else "design"}
    if gain and not dynamic:
        out["controller"] = {"K": np.atleast_2d(_real(variables["K"], source, "K")).tolist()}
    if not gain:
        design = {}
        for key in ("method", "formulation"):
            text = _text(variables[key], source, key) if key in variables else ""
            if text:
                design[key] = text
        if design:
            out["design"] = design
    return out


def read_mat_problem(
    path: str | os.PathLike[str], *, name: str | None = None, gain: bool = False
) -> dict[str, Any]:
    """:func:`read_mat` then :func:`mat_problem_dict`, checked by
    :func:`lmisafe.model.loading.build_problem` (InputError naming the file and field)."""
    from lmisafe.model.loading import build_problem

    data = mat_problem_dict(read_mat(path), source=str(path), name=name, gain=gain)
    build_problem(data, source=str(path))
    return data
