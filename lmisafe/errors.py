"""The exception family of lmisafe and the exit code each one maps to.

One place maps outcomes to exit codes (``cli.py`` reads ``exit_code``), the same for every verb:

* 0 success (feasible and verified, certificate valid),
* 1 the answer is no (:class:`Infeasible`, :class:`CertificateRejected`),
* 2 bad input or usage (:class:`InputError`),
* 3 solver or numerical failure (:class:`SolverFailure`): nothing trusted was produced.
"""

from __future__ import annotations

__all__ = [
    "CertificateRejected",
    "Infeasible",
    "InputError",
    "LmisafeError",
    "SolverFailure",
    "describe",
    "require_mapping",
]


class LmisafeError(Exception):
    """Base class: every error lmisafe raises on purpose carries an exit code."""

    exit_code = 3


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

    exit_code = 2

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


class Infeasible(LmisafeError):
    """The solvers established that the conditions have no solution (exit 1)."""

    exit_code = 1


class CertificateRejected(LmisafeError):
    """A certificate (or a solver's candidate) failed the independent re-check (exit 1)."""

    exit_code = 1


class SolverFailure(LmisafeError):
    """Solver or numerical failure after the fallback: nothing trusted was produced (exit 3)."""

    exit_code = 3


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
