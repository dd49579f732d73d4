"""Random polytopic test problems for the scaling benchmarks (fixed seeds; not a test module).

The generator is the package's (:func:`lmisafe.studies.generate.rand_problem`, shared with
``lmisafe study``); this module re-exports it for the benchmark scripts.
"""

from __future__ import annotations

from lmisafe.studies.generate import rand_problem

__all__ = ["rand_problem"]
