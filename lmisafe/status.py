"""The one status vocabulary of lmisafe and the one map from outcome to exit code.

Every verdict lmisafe reports -- a design, a sweep point, a verification, a condition of a
verification, a bad input -- is a :class:`Status`.  It is a ``str`` enum, so it compares equal
to its value (``Status.FEASIBLE == "feasible"``) and is written to JSON and CSV as that value;
the published formats are unchanged.  :attr:`Status.exit_code` is the only place an outcome
becomes an exit code (the same for every verb):

* 0 success: ``feasible`` (a certificate that passed the independent check), ``valid``;
* 1 the answer is no: ``infeasible``, ``rejected``;
* 2 bad input or usage: ``bad-input``, ``malformed`` (a certificate that cannot be read);
* 3 solver or numerical failure, nothing trusted: ``failed``; ``undecided`` (a solver said
  "infeasible" but no Farkas certificate passed the independent check); ``inconclusive``
  (``verify --float-only``: float rounding decided neither way; not a rejection).

Solver statuses (cvxpy's ``optimal``, ``infeasible``...) are not verdicts and are not in this
vocabulary: only :mod:`lmisafe.solving.policy` reads them.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["EXIT_CODES", "INTERRUPTED", "Status", "worst"]

#: Exit code of a run stopped by Ctrl-C (128 + SIGINT, the shell's convention).
INTERRUPTED = 130


class Status(StrEnum):
    """A verdict (see the module docstring)."""

    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    FAILED = "failed"
    UNDECIDED = "undecided"
    VALID = "valid"
    REJECTED = "rejected"
    INCONCLUSIVE = "inconclusive"
    BAD_INPUT = "bad-input"
    MALFORMED = "malformed"
    # one condition of a verification: float mode (pass / fail) and exact mode (proved /
    # violated); ``inconclusive`` is shared
    PASS = "pass"
    FAIL = "fail"
    PROVED = "proved"
    VIOLATED = "violated"

    @property
    def exit_code(self) -> int:
        """The exit code of this outcome (module docstring)."""
        return EXIT_CODES[self]

    @property
    def ok(self) -> bool:
        """Success: exit code 0."""
        return EXIT_CODES[self] == 0


EXIT_CODES: dict[Status, int] = {
    Status.FEASIBLE: 0,
    Status.VALID: 0,
    Status.PASS: 0,
    Status.PROVED: 0,
    Status.INFEASIBLE: 1,
    Status.REJECTED: 1,
    Status.INCONCLUSIVE: 3,
    Status.FAIL: 1,
    Status.VIOLATED: 1,
    Status.BAD_INPUT: 2,
    Status.MALFORMED: 2,
    Status.FAILED: 3,
    Status.UNDECIDED: 3,
}


def worst(codes: list[int]) -> int:
    """The exit code of a run of many verdicts that reports them all (a sweep, a study):
    0 when it ran, 3 if any verdict was a numerical failure (nothing trusted for it)."""
    return 3 if any(c == 3 for c in codes) else 0
