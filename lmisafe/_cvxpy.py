"""Importing cvxpy without paying for scipy.stats: :func:`import_cvxpy`.

Measured (``python -X importtime -c "import cvxpy"``, cvxpy 1.9, scipy 1.17): about 40% of
cvxpy's import time is ``scipy.stats``, pulled in by one line,
``from scipy.stats import entropy`` in ``cvxpy/atoms/quantum_rel_entr.py``; ``entropy`` is
called only when that atom is evaluated numerically, which no lmisafe program does.

:func:`import_cvxpy` defers it.  While ``import cvxpy`` runs, ``sys.modules["scipy.stats"]``
is a stub module whose ``entropy`` is a wrapper that imports the real ``scipy.stats`` on its
first call (any other attribute does the same; dunder names raise AttributeError, so the
import machinery probing ``__path__``, ``__spec__``... does not trigger a real import).
Right after the import the stub is removed from ``sys.modules`` (and from the ``scipy``
package namespace), so any later ``import scipy.stats`` imports the real module.  Nothing
of cvxpy's behaviour changes: the atom holds the wrapper, which calls the real function.

Guarded: when ``scipy.stats`` or ``cvxpy`` is already imported, when the environment variable
``LMISAFE_PLAIN_CVXPY_IMPORT`` is set, or when the import with the stub fails in any way (a
cvxpy whose layout changed), cvxpy is imported the ordinary way.  Every lmisafe import of
cvxpy goes through this function (it is cheap once cvxpy is loaded).

References
----------
PEP 451 (module specs, ``sys.modules`` lookups before finders); Python's ``-X importtime``.
"""

from __future__ import annotations

import importlib
import os
import sys
import types
from typing import Any

__all__ = ["import_cvxpy", "stats_deferred"]

_NAME = "scipy.stats"
_STATE = {"deferred": False}


def _real_stats() -> types.ModuleType:
    """The real scipy.stats (imported now if needed; drops the stub if it is still in place)."""
    if isinstance(sys.modules.get(_NAME), _StatsStub):
        del sys.modules[_NAME]
    return importlib.import_module(_NAME)


class _StatsStub(types.ModuleType):
    """Stand-in for scipy.stats during ``import cvxpy``; any attribute use imports the real
    module (dunder names excepted: the import system probes them)."""

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(_real_stats(), name)


def _entropy(*args: Any, **kwargs: Any) -> Any:
    """scipy.stats.entropy, importing scipy.stats on the first call."""
    return _real_stats().entropy(*args, **kwargs)


def _remove_stub(stub: _StatsStub) -> None:
    if sys.modules.get(_NAME) is stub:
        del sys.modules[_NAME]
    scipy = sys.modules.get("scipy")
    if scipy is not None and scipy.__dict__.get("stats") is stub:
        del scipy.__dict__["stats"]


def stats_deferred() -> bool:
    """Whether this process imported cvxpy with scipy.stats deferred."""
    return _STATE["deferred"]


def import_cvxpy() -> types.ModuleType:
    """``import cvxpy``, without importing scipy.stats if possible (see the module doc)."""
    done = sys.modules.get("cvxpy")
    if done is not None:
        return done
    if _NAME in sys.modules or os.environ.get("LMISAFE_PLAIN_CVXPY_IMPORT"):
        return importlib.import_module("cvxpy")
    stub = _StatsStub(_NAME)
    stub.entropy = _entropy  # type: ignore[attr-defined]
    sys.modules[_NAME] = stub
    try:
        import cvxpy
    except Exception:  # anything unexpected: start again the ordinary way
        _remove_stub(stub)
        for mod in [m for m in sys.modules if m == "cvxpy" or m.startswith("cvxpy.")]:
            del sys.modules[mod]
        return importlib.import_module("cvxpy")
    finally:
        _remove_stub(stub)
    _STATE["deferred"] = _NAME not in sys.modules
    return cvxpy
