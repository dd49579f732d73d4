# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # A plant of your own, from python-control
#
# A DC motor position loop: states θ (rad) and ω (rad/s), input the voltage V (V) with
# |V| ≤ 12 V, and an uncertain load inertia J ∈ [0.01, 0.02] kg m². With the winding's
# inductance neglected, J ω' = −(b + K_t K_e / R) ω + (K_t / R) V. The two values of J give
# the two vertices of the polytope; `lmisafe.from_statespace` turns the python-control
# systems into a problem.

# %%
import control
import matplotlib.pyplot as plt
import numpy as np

import lmisafe
from lmisafe.model.sets import ellipse_2d
from lmisafe.studies.simulate import simulate
from lmisafe.studies.trajectories import closed_loop_from_certificate, integrate

b, Kt, Ke, R = 0.1, 0.5, 0.5, 2.0


def motor(J: float) -> control.StateSpace:
    A = [[0.0, 1.0], [0.0, -(b + Kt * Ke / R) / J]]
    B = [[0.0], [Kt / (R * J)]]
    return control.ss(A, B, np.eye(2), np.zeros((2, 1)), states=["theta", "omega"], inputs=["V"])


vertices = [motor(J) for J in (0.01, 0.02)]
# safe: |theta| <= 1 rad and |omega| <= 20 rad/s inscribed; initial: |theta| <= 0.4 rad
S = np.diag([1.0, 1 / 20**2])
H = np.diag([1 / 0.4**2, 1 / 2.0**2])
prob = lmisafe.from_statespace(
    vertices,
    u_max=12.0,
    H=H,
    h=1.0,
    S=S,
    s=1.0,
    states=[{"name": "theta", "unit": "rad"}, {"name": "omega", "unit": "rad/s"}],
    inputs=[{"name": "V", "unit": "V"}],
)
res = lmisafe.design(prob)
print(prob.method, prob.formulation, "->", res.status)
assert res.feasible

# %% [markdown]
# An independent look at the gain: python-control's poles of A_i + B_i K at both vertices
# (the linear region), and a falsification campaign of the saturated loop from the
# boundaries of B and I.

# %%
K = np.array(res.certificate["controller"]["K"])
print("K =", K.round(3).tolist(), "(V/rad, V/(rad/s))")
for J, sys in zip((0.01, 0.02), vertices, strict=True):
    poles = control.ss(sys.A + sys.B @ K, sys.B, sys.C, sys.D).poles()
    print(f"J = {J}: closed-loop poles {np.round(poles, 2)}")
    assert np.all(poles.real < 0)
loop = closed_loop_from_certificate(res.certificate)
sim = simulate(loop, samples=8, t_final=3.0)
worst = max(r.max_safe_level for r in sim.runs)
print(f"{len(sim.runs)} runs, largest x'Sx/s = {worst:.3f} (<= 1: stayed in S)")
assert worst <= 1 + 1e-6

# %% [markdown]
# The phase plane: S, the certified barrier B, I, and trajectories at both inertias from
# points on ∂B, where the 12 V limit is active.

# %%
P, p = np.array(res.certificate["barrier"]["P"]), res.certificate["barrier"]["p"]
fig, ax = plt.subplots(figsize=(6, 4.5))
for M, m, style, label in [(S, 1.0, "k-", "S"), (P, p, "b-", "B"), (H, 1.0, "g--", "I")]:
    pts = ellipse_2d(M, m)
    ax.plot(pts[:, 0], pts[:, 1], style, label=label)
for sys, colour in zip(vertices, ("tab:red", "tab:orange"), strict=True):
    for x0 in ellipse_2d(P, p, num=7)[:-1]:
        tr = integrate(sys.A, sys.B, K, np.array([12.0]), x0, 3.0, S)
        ax.plot(tr.x[:, 0], tr.x[:, 1], color=colour, lw=0.8)
ax.set_xlabel("theta [rad]")
ax.set_ylabel("omega [rad/s]")
ax.legend(loc="upper right")
ax.set_title("DC motor, |V| <= 12 V, J in [0.01, 0.02] kg m^2")
plt.show()
