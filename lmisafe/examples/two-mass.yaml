# The two-mass-spring benchmark of Wie and Bernstein (1992): two unit masses joined by a
# spring of uncertain stiffness k in [0.5, 2] (nominal 1), a force u on mass 1, the position
# of mass 2 to be regulated; states x1, x2 [m] (positions), v1, v2 [m/s] (velocities):
#   x1' = v1, x2' = v2, v1' = (-k x1 + k x2 + u) / m1, v2' = (k x1 - k x2) / m2,
# m1 = m2 = 1 kg, |u| <= 1 N (the benchmark's control-effort limit).  Affine in k: the two
# interval ends are the vertices.  Safe: every position within 2 m and velocity within
# 2 m/s (ellipsoid); initial: x'x <= h (max-h finds the largest h).
# Reference: B. Wie and D. S. Bernstein, "Benchmark problems for robust control design",
# J. Guidance, Control, and Dynamics 15(5):1057-1059, 1992 (problem 1).
name: two-mass
description: two-mass-spring benchmark (Wie and Bernstein 1992), uncertain stiffness, |u| <= 1 N
states:
  - {name: x1, unit: m}
  - {name: x2, unit: m}
  - {name: v1, unit: m/s}
  - {name: v2, unit: m/s}
inputs:
  - {name: u, unit: N}
system:
  parameters: {k: [0.5, 2.0]}
  A:
    - [0, 0, 1, 0]
    - [0, 0, 0, 1]
    - ["-k", "k", 0, 0]
    - ["k", "-k", 0, 0]
  B: [[0], [0], [1], [0]]
saturation: {u_max: [1.0]}
initial: {H: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], h: 0.01}
safe: {S: [[0.25, 0, 0, 0], [0, 0.25, 0, 0], [0, 0, 0.25, 0], [0, 0, 0, 0.25]], s: 1.0}
design: {method: theorem4, objective: max-h, formulation: exact}
