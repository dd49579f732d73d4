# Problem P1 for Example 2 of Lacerda & Silva without saturation: Theorem 3 (LMIs (14)-(18),
# one P_i per vertex, slack X1, X2) certifies a barrier E(P(alpha), p) for the GIVEN gain K
# (the paper's OP2 gain of Example 2), then OP1 (21) gives E(V, p) inside every E(P_i, p).
# Same eight vertices, I and S as problems/example2.yaml.
#   lmisafe design problems/example2-theorem3.yaml                        # the paper's Theorem 3
#   lmisafe design problems/example2-theorem3.yaml --objective max-trace  # p = 1, min sum tr P_i
name: example2-theorem3
system:
  vertices:
    - A: [[0.0, 1.0], [-1.0, -1.0]]   # m=0.5, Ke=0.5, Kv=0.5
      B: [[0.0], [2.0]]
    - A: [[0.0, 1.0], [-1.0, -3.0]]   # m=0.5, Ke=0.5, Kv=1.5
      B: [[0.0], [2.0]]
    - A: [[0.0, 1.0], [-3.0, -1.0]]   # m=0.5, Ke=1.5, Kv=0.5
      B: [[0.0], [2.0]]
    - A: [[0.0, 1.0], [-3.0, -3.0]]   # m=0.5, Ke=1.5, Kv=1.5
      B: [[0.0], [2.0]]
    - A: [[0.0, 1.0], [-0.3333333333333333, -0.3333333333333333]]   # m=1.5, Ke=0.5, Kv=0.5
      B: [[0.0], [0.6666666666666666]]
    - A: [[0.0, 1.0], [-0.3333333333333333, -1.0]]   # m=1.5, Ke=0.5, Kv=1.5
      B: [[0.0], [0.6666666666666666]]
    - A: [[0.0, 1.0], [-1.0, -0.3333333333333333]]   # m=1.5, Ke=1.5, Kv=0.5
      B: [[0.0], [0.6666666666666666]]
    - A: [[0.0, 1.0], [-1.0, -1.0]]   # m=1.5, Ke=1.5, Kv=1.5
      B: [[0.0], [0.6666666666666666]]
initial: {H: [[1, 0], [0, 1]], h: 0.16}
safe: {S: [[1, 0], [0, 1]], s: 1.0}
controller: {K: [[-0.1231, -1.0461]]}
design: {method: theorem3, objective: feasibility, formulation: paper, margin: 1.0e-6}
solver: {name: clarabel}
