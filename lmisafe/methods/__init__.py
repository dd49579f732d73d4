"""The method registry: one entry per theorem, each with its formulation *and* its checks.

A method cannot be added without its verification: :class:`Method` requires both
``formulate`` (the cvxpy program, importing cvxpy only when called) and ``conditions`` (the
numpy/rational statement of what a certificate of this method must satisfy), plus the
certificate fields that the conditions read.

=====================  =====================================================================
name                   what it is
=====================  =====================================================================
theorem4               Theorem 4 with OP2 (28): co-design of K and E(P, p) under saturation
theorem4-analysis      Theorem 4's LMIs with K given (R = K W): barrier for a given K under
                       saturation (problem P1 for model (7))
corollary5             Corollary 5: co-design without saturation
theorem3               Theorem 3 with OP1 (21): barrier E(P(alpha), p) for a given K, no
                       saturation (problem P1 for model (3))
=====================  =====================================================================
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from lmisafe.errors import InputError
from lmisafe.methods.conditions import Condition

if TYPE_CHECKING:
    from lmisafe.methods.formulation import Formulation
    from lmisafe.model.problem import Problem

__all__ = ["REGISTRY", "Field", "Method", "get_method", "register"]


@dataclass(frozen=True)
class Field:
    """A numeric certificate field that a method's conditions read.

    ``path`` is dotted (``barrier.P``); ``shape`` uses the symbols ``nx``, ``nu``, ``N`` or
    integers, ``()`` for a scalar; ``per_vertex`` means a list of N such matrices;
    ``symmetric`` means the stored matrix must be exactly symmetric (else the certificate is
    malformed: the conditions are stated for symmetric P).
    """

    path: str
    shape: tuple[str | int, ...]
    per_vertex: bool = False
    symmetric: bool = False


@dataclass(frozen=True)
class Method:
    """A registered method.

    Attributes
    ----------
    name : str
        Registry name (``design.method`` in the problem file, ``method`` in a certificate).
    title : str
        One line citing the paper, e.g. "Theorem 4 (LMIs (22)-(27)), OP2 (28)".
    fields : mapping
        Value name -> :class:`Field`, the certificate numbers the conditions use.
    conditions : callable
        values -> list of :class:`~lmisafe.conditions.Condition` (numpy / Fraction only).
    formulate : callable
        Problem -> :class:`~lmisafe.formulation.Formulation` (imports cvxpy when called).
    certified : str
        What a valid certificate of this method proves, in words.
    objectives : tuple of str
        The ``design.objective`` values the formulation implements.
    formulations : tuple of str
        The ``design.formulation`` values; a certificate's ``formulation`` key selects the
        fields (``fields_by_formulation``, else ``fields``) and is passed to ``conditions``
        as ``values["formulation"]``.
    fields_by_formulation : mapping or None
        Formulation -> fields, for formulations whose certificates carry other numbers
        (the exact formulation has no sigma1, sigma2).
    problem_requires : tuple of str
        Sections the embedded problem must have (``saturation`` for Theorem 4,
        ``controller`` for a given gain); used by the published JSON Schema.
    """

    name: str
    title: str
    fields: Mapping[str, Field]
    conditions: Callable[[Mapping[str, Any]], list[Condition]]
    formulate: Callable[[Problem], Formulation]
    certified: str
    objectives: tuple[str, ...] = ("max-trace", "feasibility")
    formulations: tuple[str, ...] = ("paper",)
    fields_by_formulation: Mapping[str, Mapping[str, Field]] | None = None
    problem_requires: tuple[str, ...] = ()

    def fields_for(self, formulation: str) -> Mapping[str, Field]:
        """The certificate fields the conditions read for ``formulation``."""
        if self.fields_by_formulation and formulation in self.fields_by_formulation:
            return self.fields_by_formulation[formulation]
        return self.fields


REGISTRY: dict[str, Method] = {}


def register(method: Method) -> Method:
    REGISTRY[method.name] = method
    return method


def get_method(name: str, source: str = "", field: str = "method") -> Method:
    """The registered method ``name``, or an InputError listing the known ones."""
    _load_all()
    if name not in REGISTRY:
        raise InputError(
            "",
            source=source or None,
            field=field,
            expected="one of " + ", ".join(sorted(REGISTRY)),
            found=repr(name),
        )
    return REGISTRY[name]


def _load_all() -> None:
    from lmisafe.methods import corollary5, theorem3, theorem4  # noqa: F401  (registration)
