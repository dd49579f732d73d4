# Example 2 of Lacerda & Silva written with interval parameters: the spring-mass system (31),
# m (mass), Ke (spring stiffness) and Kv (viscous friction) each within +-50% of 1.
# lmisafe generates the 2^3 = 8 vertices at the corners of the box, in the order of
# problems/example2.yaml (m varying slowest, Kv fastest, each lower bound first), and checks
# that they cover every parameter value: the entries are not affine in m, but they depend on m
# only through 1/m, in which they are multi-affine, so the eight vertices are exact.
name: example2-parametric
system:
  parameters: {m: [0.5, 1.5], Ke: [0.5, 1.5], Kv: [0.5, 1.5]}
  A: [[0, 1], ["-Ke/m", "-Kv/m"]]
  B: [[0], ["1/m"]]
saturation: {u_max: [0.5]}
initial: {H: [[1, 0], [0, 1]], h: 0.16}
safe: {S: [[1, 0], [0, 1]], s: 1.0}
design: {method: theorem4, objective: max-trace, formulation: paper, sigma1: 1.0, margin: 1.0e-6}
solver: {name: clarabel}
