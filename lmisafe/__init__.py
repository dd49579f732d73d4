"""lmisafe: safe robust state feedback and barrier certificates for uncertain polytopic
linear systems under actuator saturation, by LMIs (Lacerda & Silva), with certificates that
are checked without trusting the solver.

The API (heavy modules load on first use, so ``import lmisafe`` stays cheap)::

    import lmisafe
    prob = lmisafe.load_problem("problems/example1.yaml", overrides=["initial.h=0.5"])
    res = lmisafe.design(prob)            # DesignResult: status, certificate, report
    rep = lmisafe.verify_certificate(res.certificate, exact=True)
    grid = lmisafe.sweep_grid(prob, "initial.h", [0.5, 0.6, 0.7])   # SweepResult: rows
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

__all__ = [
    "InputError",
    "LmisafeError",
    "Problem",
    "SolverFailure",
    "Status",
    "__version__",
    "bisect",
    "design",
    "from_statespace",
    "load_problem",
    "problem_from_dict",
    "read_certificate",
    "sets",
    "sweep_grid",
    "verify_certificate",
]

_LAZY: dict[str, str] = {
    "Problem": "model.problem",
    "load_problem": "methods.loading",
    "problem_from_dict": "methods.loading",
    "from_statespace": "methods.loading",
    "design": "studies.design",
    "read_certificate": "checking.certificate",
    "verify_certificate": "checking.verify",
    "sweep_grid": "studies.sweep",
    "bisect": "studies.sweep",
    "InputError": "errors",
    "LmisafeError": "errors",
    "SolverFailure": "errors",
    "Status": "status",
}


#: Submodules offered at the top level (``lmisafe.sets``).
_SUBMODULES = {"sets": "model.sets"}


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        import importlib

        return importlib.import_module(f".{_SUBMODULES[name]}", __name__)
    if name in _LAZY:
        import importlib

        target = _LAZY[name]
        mod = importlib.import_module(f".{target}", __name__)
        return getattr(mod, name)
    raise AttributeError(f"module 'lmisafe' has no attribute {name!r}")
