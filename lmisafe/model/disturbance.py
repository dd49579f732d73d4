"""The disturbance input of a problem (issue 29): x' = A_i x + B_i sat(u) + E_i w.

``disturbance`` in the problem file::

    disturbance:
      E: input          # w enters like the input (E_i = B_i), or a matrix (may use parameters)
      energy: 0.05      # int_0^inf w'w dt <= delta   (discrete time: sum_k w_k'w_k <= delta)
      # amplitude: 0.1  # w(t)'w(t) <= wbar^2 for every t (exactly one of the two)
      # rho: 0.4        # energy: the level of I inside B (the searched scalar; default auto)
      # lambda: 0.2     # amplitude: the S-procedure multiplier (the searched scalar; auto)

The class and its level are data; the scalar that the certificate's LMIs are bilinear in
(``rho``: I ⊆ E(P, rho) with rho >= 1 - kappa delta; ``lambda``: the S-procedure's rate) is
either given or searched by :mod:`lmisafe.studies.disturbance` (``None`` here: auto).  The
LMI blocks are :mod:`lmisafe.methods.disturbance`.

References
----------
T. Hu, Z. Lin and B. M. Chen, "An analysis and design method for linear systems subject to
actuator saturation and disturbance", Automatica 38(2), 2002.  S. Tarbouriech, G. Garcia,
J. M. Gomes da Silva Jr. and I. Queinnec, *Stability and Stabilization of Linear Systems with
Saturating Actuators*, Springer 2011, ch. 5.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

__all__ = ["AMPLITUDE", "CLASSES", "ENERGY", "Disturbance", "Performance"]

ENERGY, AMPLITUDE = "energy", "amplitude"
CLASSES = (ENERGY, AMPLITUDE)


@dataclass(frozen=True, eq=False)
class Disturbance:
    """A bounded disturbance w entering through E_i at each vertex.

    Attributes
    ----------
    kind : str
        ``energy`` (int w'w <= level; discrete: sum w_k'w_k <= level) or ``amplitude``
        (w'w <= level^2 at every instant).
    level : float
        delta (energy) or wbar (amplitude), > 0.
    E : tuple of ndarray
        E_i (n_x x n_w), one per vertex of the system.
    spec : str or list
        ``"input"`` or the matrix as written (numbers or expressions over the system's
        parameters), for :meth:`to_dict`.
    scalar : float or None
        ``rho`` (energy) or ``lambda`` (amplitude), None: searched.
    """

    kind: str
    level: float
    E: tuple[np.ndarray, ...]
    spec: Any = "input"
    scalar: float | None = None

    @property
    def n_w(self) -> int:
        return int(self.E[0].shape[1])

    @property
    def scalar_name(self) -> str:
        """The YAML key of the searched scalar: ``rho`` (energy) or ``lambda``."""
        return "rho" if self.kind == ENERGY else "lambda"

    @property
    def symbol(self) -> str:
        return "delta" if self.kind == ENERGY else "wbar"

    def with_level(self, level: float) -> Disturbance:
        return replace(self, level=float(level))

    def with_scalar(self, value: float | None) -> Disturbance:
        return replace(self, scalar=None if value is None else float(value))

    def with_E(self, E: tuple[np.ndarray, ...]) -> Disturbance:
        return replace(self, E=tuple(E))

    def describe(self, discrete: bool = False) -> str:
        """The class and level in words (the certified sentence's clause); ``discrete``:
        the energy is the sum over the steps."""
        into = "like the input (E_i = B_i)" if self.spec == "input" else "through E"
        if self.kind == ENERGY:
            total = "Σ_k w_k'w_k" if discrete else "∫w'w"
            return f"every disturbance w of energy {total} ≤ δ = {self.level:.6g} entering {into}"
        return f"every disturbance w with w'w ≤ w̄², w̄ = {self.level:.6g}, entering {into}"

    def to_dict(self) -> dict[str, Any]:
        spec = self.spec if isinstance(self.spec, str) else [list(r) for r in self.spec]
        out: dict[str, Any] = {"E": spec, self.kind: self.level}
        if self.scalar is not None:
            out[self.scalar_name] = self.scalar
        return out


@dataclass(frozen=True, eq=False)
class Performance:
    """The performance output z = Cz x + Dz sat(u) of the L2 gain (``performance`` in the
    problem file; issue 29's ``min-l2-gain``): Cz (n_z x n_x), Dz (n_z x n_u)."""

    Cz: np.ndarray
    Dz: np.ndarray

    @property
    def n_z(self) -> int:
        return int(self.Cz.shape[0])

    def to_dict(self) -> dict[str, Any]:
        return {"Cz": self.Cz.tolist(), "Dz": self.Dz.tolist()}
