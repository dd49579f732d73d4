# Example 1 of Lacerda & Silva with Hu & Lin's composite nonlinear feedback (issue 30): the
# barrier is the convex hull of J = 4 ellipsoids and the controller a gain F_k per piece,
# combined by the hull's gamma*(x), u = sat(F(gamma*(x)) x).  max-h certifies h = 0.7668,
# against 0.6926 for Theorem 4's linear gain, 0.7247 for hull (J = 4, one linear gain) and
# h ~ 0.7835 for any controller whatsoever (lmisafe bound --any-controller).
name: example1-composite
system:
  vertices:
    - A: [[0.8, 0.7], [-0.4, -0.6]]
      B: [[1, 1], [1, 1]]
saturation: {u_max: [0.3, 0.3]}
initial: {H: [[1, 0], [0, 1]], h: 0.16}
safe: {S: [[1, 0], [0, 1]], s: 1.0}
design: {method: hull-composite, objective: max-h, formulation: exact, pieces: 4}
solver: {name: clarabel}
