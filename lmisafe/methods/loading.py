"""The public problem loaders: the model's validation, then the registry's method rule.

:func:`lmisafe.model.loading.build_problem` checks every field of a problem mapping; which
method runs when the file names none, and what that method demands of the problem (a given K,
saturation limits, an objective it implements), is the registry's
(:func:`lmisafe.methods.resolve`).  These two functions compose them; they are the
``lmisafe.load_problem`` and ``lmisafe.problem_from_dict`` of the API.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

from lmisafe.methods import resolve
from lmisafe.model.loading import build_problem, read_problem
from lmisafe.model.problem import Problem

__all__ = ["load_problem", "problem_from_dict"]


def load_problem(
    path: str | os.PathLike[str], overrides: Sequence[str] = (), *, strict: bool = False
) -> Problem:
    """Load, override and validate a problem file (see
    :func:`lmisafe.model.loading.read_problem`), its method resolved and checked.

    Raises
    ------
    InputError
        For anything wrong with the file, an override, or the method's requirements
        (exit code 2 on the CLI).
    """
    return resolve(read_problem(path, overrides, strict=strict))


def problem_from_dict(
    data: Mapping[str, Any], source: str = "<problem>", *, strict: bool = False
) -> Problem:
    """Validate a raw problem mapping (from YAML or a certificate) into a Problem whose
    method is resolved and checked (``strict``: non-multi-affine parameters are errors)."""
    return resolve(build_problem(data, source, strict=strict))


def from_statespace(systems: Any, **options: Any) -> Problem:
    """A problem from a python-control ``StateSpace`` or a list of them (the vertices of the
    polytope), validated like a file and its method resolved; ``options`` as for
    :func:`lmisafe.model.statespace.statespace_dict` (``h`` and ``s`` required)::

        import control, lmisafe
        prob = lmisafe.from_statespace([control.ss(A1, B1, C, D), control.ss(A2, B2, C, D)],
                                       u_max=[1.0], h=0.1, s=1.0)
    """
    from lmisafe.model.statespace import statespace_dict

    return problem_from_dict(statespace_dict(systems, **options), source="from_statespace")
