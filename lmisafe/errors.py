"""The exception family of lmisafe; each carries the exit code of its :class:`Status`.

Verdicts (feasible, infeasible, valid, rejected) are results, not exceptions; what is raised
is what stops a command: bad input or usage (:class:`InputError`, ``bad-input``, exit 2) and
a failure that left nothing trusted (:class:`SolverFailure`, ``failed``, exit 3).  The one
map from outcome to exit code is :mod:`lmisafe.status`.
"""

from __future__ import annotations

from lmisafe.status import Status

__all__ = [
    "InputError",
    "LmisafeError",
    "SolverFailure",
    "describe",
    "require_mapping",
]


class LmisafeError(Exception):
    """Base class: every error lmisafe raises on purpose carries an exit code."""

    exit_code = Status.FAILED.exit_code


class InputError(LmisafeError, ValueError):
    """Bad input or usage: names the file, the field, what was expected and what was found.

    Parameters
    ----------
    message : str
        What is wrong, in words a user understands (used alone when the structured parts
        are not given).
    source : str, optional
        The file (or ``--set`` option) the bad value came from.
    field : str, optional
        Dotted path of the field, e.g. ``system.vertices[1].A``.
    expected, found : str, optional
        What the field should hold and what it holds.
    """

    exit_code = Status.BAD_INPUT.exit_code

    def __init__(
        self,
        message: str = "",
        *,
        source: str | None = None,
        field: str | None = None,
        expected: str | None = None,
        found: str | None = None,
    ) -> None:
        self.source = source
        self.field = field
        self.expected = expected
        self.found = found
        parts = []
        if source:
            parts.append(str(source))
        if field:
            parts.append(field)
        head = ": ".join(parts)
        body = message
        if expected is not None:
            body = (body + "; " if body else "") + f"expected {expected}"
            if found is not None:
                body += f" but found {found}"
        self.detail = body
        super().__init__(f"{head}: {body}" if head else body)


class SolverFailure(LmisafeError):
    """Solver or numerical failure after the fallback: nothing trusted was produced (exit 3)."""

    exit_code = Status.FAILED.exit_code


def require_mapping(
    value: object, source: str | None, field: str, expected: str = "a mapping"
) -> None:
    """InputError naming ``field`` unless ``value`` is a mapping (JSON object / YAML map)."""
    from collections.abc import Mapping

    if not isinstance(value, Mapping):
        raise InputError(
            "", source=source, field=field, expected=expected, found=type(value).__name__
        )


def describe(value: object) -> str:
    """A found value in words for an error message (type and a short repr)."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"a boolean ({value})"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return f"a list of length {len(value)}"
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"
