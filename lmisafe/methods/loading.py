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
