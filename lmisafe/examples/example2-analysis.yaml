# Problem P1 for Example 2 of Lacerda & Silva WITH saturation (mu_0 = 0.5): Theorem 4's LMIs
# (22)-(27) with the gain K given (R = K W), OP2 (28) maximizes trace(W).  K is the gain the
# paper reports for Example 2.  Same eight vertices, I and S as problems/example2.yaml.
#   lmisafe design problems/example2-analysis.yaml
name: example2-analysis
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
saturation: {u_max: [0.5]}
initial: {H: [[1, 0], [0, 1]], h: 0.16}
safe: {S: [[1, 0], [0, 1]], s: 1.0}
controller: {K: [[-0.1231, -1.0461]]}
design: {method: theorem4-analysis, objective: max-trace, formulation: paper, sigma1: 1.0, margin: 1.0e-6}
solver: {name: clarabel}
