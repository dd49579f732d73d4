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
# # The paper's examples
#
# Lacerda & Silva's Example 2 (a spring-mass system whose mass, stiffness and friction are
# each within ±50 %: eight vertices, |u| ≤ 0.5) and Example 1 (open-loop unstable, two
# saturated inputs). lmisafe designs K and the barrier B = E(P, p) by Theorem 4 and OP2,
# checks the certificate independently, and reproduces the paper's numbers.

# %%
import matplotlib.pyplot as plt
import numpy as np

import lmisafe
from lmisafe.model.bundled import examples_dir
from lmisafe.model.sets import ellipse_2d
from lmisafe.studies.trajectories import integrate

ex2 = lmisafe.load_problem(examples_dir() / "example2.yaml")
res = lmisafe.design(ex2)
print(res.status, res.message)

# %% [markdown]
# `feasible` means the certificate passed the independent check. The paper reports
# P = [[1.5953, 0.4833], [0.4833, 1.3924]]; the exact rational check proves every LMI.

# %%
cert = res.certificate
P, p = np.array(cert["barrier"]["P"]), cert["barrier"]["p"]
K = np.array(cert["controller"]["K"])
print("P =", P.round(4).tolist(), " p =", round(p, 6), " K =", K.round(4).tolist())
assert np.allclose(P, [[1.5953, 0.4833], [0.4833, 1.3924]], atol=1e-4)
report = lmisafe.verify_certificate(cert, exact=True)
print(report.message)
assert report.valid

# %% [markdown]
# Example 1: the paper says Theorem 4 is feasible up to h = 0.68. A bisection on the initial
# level h, each probe a verified design (or a checked proof of infeasibility), brackets the
# boundary of the paper's LMIs.

# %%
ex1 = lmisafe.load_problem(examples_dir() / "example1.yaml")
br = lmisafe.bisect(ex1, "initial.h", 0.6, 0.75, tol=1e-3)
print(f"feasible at h = {br.lower:.4f}, infeasible at h = {br.upper:.4f}")
assert br.lower >= 0.68

# %% [markdown]
# The figure of Example 2: I, S, B and trajectories of the saturated closed loop
# x' = A_i x + B_i sat(Kx) at the eight vertices, from points on the boundary of B.

# %%
fig, ax = plt.subplots(figsize=(5.5, 5))
for M, m, style, label in [
    (ex2.S, ex2.s, "k-", "S"),
    (P, p, "b-", "B = E(P, p)"),
    (ex2.H, ex2.h, "g--", "I"),
]:
    pts = ellipse_2d(M, m)
    ax.plot(pts[:, 0], pts[:, 1], style, label=label)
starts = ellipse_2d(P, p, num=9)[:-1]
Sn = ex2.S / ex2.s
for A, B, x0 in zip(ex2.A, ex2.B, starts, strict=True):
    traj = integrate(A, B, K, ex2.u_max, x0, 20.0, Sn)
    ax.plot(traj.x[:, 0], traj.x[:, 1], "r-", lw=0.8)
ax.set_xlabel("x1")
ax.set_ylabel("x2")
ax.set_aspect("equal")
ax.legend(loc="upper right")
ax.set_title("Example 2: Theorem 4 + OP2, one trajectory per vertex")
plt.show()
