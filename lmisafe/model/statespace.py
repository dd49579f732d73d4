"""Problems from python-control: a ``StateSpace`` (nominal, Remark 4) or a list of them (the
vertices (A_i, B_i) of the polytope (1)) as the raw problem mapping of a problem file.

Duck-typed: anything with ``A``, ``B`` (and optionally ``dt``, ``state_labels``,
``input_labels``) works, so python-control is needed only by the caller; C and D are not
part of the model (state feedback).  The mapping goes through the same validation as a
file (:func:`lmisafe.model.loading.build_problem`), so every error names the field.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from lmisafe.errors import InputError, describe

__all__ = ["statespace_dict"]

_DEFAULT_LABEL = re.compile(r"[xu]\[\d+\]")


def _labels(sys: Any, attr: str, given: Sequence[Any] | None) -> list[Any] | None:
    """The caller's names, else python-control's labels unless they are its defaults
    (``x[0]``, ``u[0]``...)."""
    if given is not None:
        return list(given)
    labels = list(getattr(sys, attr, None) or [])
    if labels and not all(_DEFAULT_LABEL.fullmatch(str(x)) for x in labels):
        return [str(x) for x in labels]
    return None


def statespace_dict(
    systems: Any,
    *,
    h: float,
    s: float,
    H: Any = None,
    S: Any = None,
    u_max: Any = None,
    K: Any = None,
    states: Sequence[Any] | None = None,
    inputs: Sequence[Any] | None = None,
    name: str = "statespace",
    design: Mapping[str, Any] | None = None,
    solver: Mapping[str, Any] | None = None,
    controller: Any = None,
    feedback: str = "negative",
    anti_windup: Any = None,
) -> dict[str, Any]:
    """The problem mapping for one system or a list of vertex systems.

    ``H``, ``S`` default to the identity (I = E(I, h), S = E(I, s)); ``u_max`` a number or
    one limit per input (None: no saturation); ``K`` a given gain (problem P1);
    ``states``/``inputs`` names (strings) or ``{name, unit}`` mappings.  A discrete-time
    system (python-control's ``dt`` > 0, or True) gives ``time: {kind: discrete, step: dt}``
    (the ``dt-`` methods); every vertex must have the same ``dt``.

    ``controller``: a dynamic controller as a StateSpace (Ac, Bc, Cc, Dc) from the plant's
    measured output y = C x (the plant's C, the same at every vertex, with D = 0) to u, in
    python-control's ``feedback`` convention: ``negative`` (default, as
    ``control.feedback(P * C)``: u = -C(s) y) or ``positive`` (u = C(s) y).  ``anti_windup``:
    ``"design"`` (the ``anti-windup`` method designs Ec) or a given Ec (n_c x n_u); see
    :mod:`lmisafe.model.loop`.
    """
    vertices = list(systems) if isinstance(systems, list | tuple) else [systems]
    if not vertices:
        raise InputError(
            "",
            source="from_statespace",
            field="systems",
            expected="a system",
            found="an empty list",
        )
    rows = []
    steps: set[float | None] = set()
    for i, sys in enumerate(vertices):
        fld = f"systems[{i}]"
        if not (hasattr(sys, "A") and hasattr(sys, "B")):
            raise InputError(
                "",
                source="from_statespace",
                field=fld,
                expected="a StateSpace (with A and B)",
                found=describe(sys),
            )
        dt = getattr(sys, "dt", 0)
        if dt is True:  # python-control's "discrete, step unspecified"
            steps.add(None)
        elif dt in (0, None, False):
            steps.add(0.0)
        else:
            steps.add(_number(dt, f"{fld}.dt"))
        rows.append({"A": _matrix(sys.A, f"{fld}.A"), "B": _matrix(sys.B, f"{fld}.B")})
    if len(steps) > 1:
        raise InputError(
            "",
            source="from_statespace",
            field="systems[*].dt",
            expected="one sampling time for every vertex (0: continuous)",
            found=", ".join(sorted(repr(x) for x in steps)),
        )
    n = len(rows[0]["A"])
    eye = np.eye(n).tolist()
    out: dict[str, Any] = {"name": name}
    st = _labels(vertices[0], "state_labels", states)
    ip = _labels(vertices[0], "input_labels", inputs)
    if st is not None:
        out["states"] = st
    if ip is not None:
        out["inputs"] = ip
    out["system"] = {"vertices": rows}
    (step,) = steps
    if step != 0.0:  # a discrete-time model (lmisafe's dt- methods)
        out["time"] = {"kind": "discrete"} | ({"step": step} if step is not None else {})
    if u_max is not None:
        out["saturation"] = {"u_max": _matrix(u_max, "u_max")}
    out["initial"] = {"H": eye if H is None else _matrix(H, "H"), "h": h}
    out["safe"] = {"S": eye if S is None else _matrix(S, "S"), "s": s}
    if K is not None:
        out["controller"] = {"K": np.atleast_2d(_matrix(K, "K")).tolist()}
    if controller is not None:
        if K is not None:
            raise InputError(
                "",
                source="from_statespace",
                field="K",
                expected="no static gain with a dynamic controller",
                found="both K and controller",
            )
        out.update(_dynamic(vertices, controller, feedback, anti_windup))
    if design:
        out["design"] = dict(design)
    if solver:
        out["solver"] = dict(solver)
    return out


def _number(value: Any, fld: str) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(
            "", source="from_statespace", field=fld, expected="a number", found=describe(value)
        ) from None


def _matrix(value: Any, fld: str) -> Any:
    """A real array as nested lists (a scalar as a number), or InputError naming ``fld``."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        found = f"dtype {value.dtype}" if isinstance(value, np.ndarray) else describe(value)
        raise InputError(
            "", source="from_statespace", field=fld, expected="real numbers", found=found
        ) from None
    return a.tolist()


def _dynamic(vertices: Sequence[Any], ctl: Any, feedback: str, aw: Any) -> dict[str, Any]:
    """The ``output``, ``controller.dynamic`` and ``anti_windup`` sections of a dynamic
    controller given as a StateSpace (see :func:`statespace_dict`)."""
    if feedback not in ("negative", "positive"):
        raise InputError(
            "",
            source="from_statespace",
            field="feedback",
            expected="negative or positive",
            found=describe(feedback),
        )
    Cs = []
    for i, sys in enumerate(vertices):
        if not hasattr(sys, "C"):
            raise InputError(
                "",
                source="from_statespace",
                field=f"systems[{i}].C",
                expected="the measured output y = C x",
                found="none",
            )
        D = np.asarray(getattr(sys, "D", 0.0), dtype=float)
        if np.any(D != 0):
            raise InputError(
                "",
                source="from_statespace",
                field=f"systems[{i}].D",
                expected="D = 0 (y = C x, a strictly proper plant)",
                found="a nonzero D",
            )
        Cs.append(np.asarray(_matrix(sys.C, f"systems[{i}].C"), dtype=float))
    if any(c.shape != Cs[0].shape or np.any(c != Cs[0]) for c in Cs):
        raise InputError(
            "",
            source="from_statespace",
            field="systems[*].C",
            expected="the same C at every vertex",
            found="different ones",
        )
    for key in ("A", "B", "C", "D"):
        if not hasattr(ctl, key):
            raise InputError(
                "",
                source="from_statespace",
                field=f"controller.{key}",
                expected="a StateSpace controller (A, B, C, D)",
                found=describe(ctl),
            )
    sign = -1.0 if feedback == "negative" else 1.0
    mats = {
        k: np.atleast_2d(np.asarray(_matrix(getattr(ctl, k), f"controller.{k}"))) for k in "ABCD"
    }
    # u = C(s) e with e = sign y: the controller's input is negated, never its state, so xc
    # (and a given anti-windup gain Ec acting on it) is the caller's realization's state
    dynamic = {
        "Ac": mats["A"].tolist(),
        "Bc": (sign * mats["B"]).tolist(),
        "Cc": mats["C"].tolist(),
        "Dc": (sign * mats["D"]).tolist(),
    }
    out: dict[str, Any] = {
        "output": {"C": np.atleast_2d(Cs[0]).tolist()},
        "controller": {"dynamic": dynamic},
    }
    if aw is not None:
        out["anti_windup"] = {"Ec": aw if isinstance(aw, str) else _matrix(aw, "anti_windup")}
    return out
