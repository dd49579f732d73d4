# Example 2 of Lacerda & Silva: spring-mass system (31) with m, Ke, Kv each within +-50% of 1.
# Eight vertices, listed explicitly (order: m, Ke, Kv over {0.5, 1.5}, last varying fastest):
#   A = [[0, 1], [-Ke/m, -Kv/m]], B = [[0], [1/m]].  mu_0 = 0.5; I and S as in Example 1.
name: example2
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
design: {method: theorem4, objective: max-trace, formulation: paper, sigma1: 1.0, margin: 1.0e-6}
solver: {name: clarabel}
