# Example 1 of Lacerda & Silva (system (30), borrowed from Wang et al.): open-loop unstable,
# two saturated inputs with mu_0 = 0.3, safe set the unit disc, initial set x'x <= 0.16.
name: example1
system:
  vertices:
    - A: [[0.8, 0.7], [-0.4, -0.6]]
      B: [[1, 1], [1, 1]]
saturation: {u_max: [0.3, 0.3]}
initial: {H: [[1, 0], [0, 1]], h: 0.16}
safe: {S: [[1, 0], [0, 1]], s: 1.0}
design: {method: theorem4, objective: max-trace, formulation: paper, sigma1: 1.0, margin: 1.0e-6}
solver: {name: clarabel}
