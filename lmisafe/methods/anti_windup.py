"""``anti-windup``: the static anti-windup gain Ec of a given dynamic controller, by LMIs.

The loop of :mod:`lmisafe.model.loop` with Ec a variable: zeta' = A~_i zeta + B~_i sat(K~ zeta),
A~_i = A0_i - R_aw Ec K~, B~_i = B0_i + R_aw Ec, where A0_i, B0_i are the loop without
anti-windup and R_aw = [0; I].  With psi(u) = u - sat(u) (the dead zone),

    zeta' = (A0_i + B0_i K~) zeta - (B0_i + R_aw Ec) psi(K~ zeta),

since A~_i + B~_i K~ = A0_i + B0_i K~: the anti-windup gain enters only through the dead
zone's input matrix.  Lemma 1's generalized sector condition psi'T(psi - G zeta) <= 0 on
the region |(K~ - G)_(j) zeta| <= mu_0(j) and V = zeta'P zeta give, after the congruence
diag(W, Y), W = P^-1, Y = T^-1, Z = G W, the LMI

    (26-aw) [[He((A0_i + B0_i K~) W), B0_i Y + R_aw X - Z'], [*, -2Y]] < 0,   X = Ec Y,

linear in (W, Y, Z, X) (Gomes da Silva & Tarbouriech 2005, Theorem 1), with (27) and the
containments as in ``dynamic-analysis``; Ec = X Y^-1.  The same X enters the discrete-time
(dt-26) block B Y alike.  The objective (max-trace, max-logdet, max-h) enlarges the
certified region; ``lmisafe compare`` reports it beside the controller without anti-windup.

The certificate holds E_aw = R_aw Ec (``controller.E_aw``, rows zero on the plant's states,
checked exactly) and verify inserts it into the embedded loop: the conditions are then
``dynamic-analysis``'s for the loop with that Ec, and the result is a certificate for a
controller anyone can implement as xc' = Ac xc + Bc y + Ec (sat(u) - u).

References
----------
J. M. Gomes da Silva Jr. and S. Tarbouriech, "Antiwindup design with guaranteed regions of
stability: an LMI-based approach", IEEE TAC 50(1), 106-111, 2005.  Tarbouriech et al.,
*Stability and Stabilization of Linear Systems with Saturating Actuators*, Springer 2011,
ch. 7.  Lacerda & Silva, Theorem 4, Lemma 1.
"""

from __future__ import annotations

from lmisafe.methods import Field
from lmisafe.methods.containment import SET_MONOTONE
from lmisafe.methods.dynamic_analysis import register_loop_methods
from lmisafe.methods.theorem4 import EXACT_FIELDS

#: E_aw = [0; Ec] (n_x + n_c) x n_u, mapped like an input matrix B (x, u*).
FIELDS = {**EXACT_FIELDS, "E_aw": Field("controller.E_aw", ("nx", "nu"), units=("x", "u*"))}

register_loop_methods(
    "anti-windup",
    "Static anti-windup synthesis (Gomes da Silva & Tarbouriech 2005), Theorem 4's LMIs",
    FIELDS,
    structure="anti-windup",
    label="anti-windup",
    requires=("saturation", "controller", "anti_windup"),
    monotone=dict(SET_MONOTONE),
    gain="With the anti-windup gain Ec of the certificate: ",
)
