# Example 2 of Lacerda & Silva (the spring-mass system (31), m, Ke, Kv each within +-50%)
# with only the position measured, y = x1, under an observer-based controller designed
# for the unsaturated nominal plant (m = Ke = Kv = 1) with python-control:
#   K = -control.place(A, B, [-1.2, -2.5]) = [-2, -2.7] (state feedback u = K x^),
#   L = control.place(A', C', [-4, -5])' = [8; 11] (the observer),
#   xc' = (A + B K - L C) xc + L y,  u = K xc.
# Static output feedback u = sat(K y) has no common quadratic barrier on these 8 vertices
# (issue 28); the observer-based loop has one: lmisafe design certifies h = 0.1025, and
# with --set 'anti_windup={Ec: design}' 0.1079.
name: example2-observer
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
output: {C: [[1, 0]]}
controller:
  dynamic:
    Ac: [[-8.0, 1.0], [-14.0, -3.7]]
    Bc: [[8.0], [11.0]]
    Cc: [[-2.0, -2.7]]
    Dc: [[0.0]]
initial: {H: [[1, 0], [0, 1]], h: 0.16}
safe: {S: [[1, 0], [0, 1]], s: 1.0}
design: {objective: max-h}
