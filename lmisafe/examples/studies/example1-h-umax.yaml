# Example 1 of the paper on a 2-D grid: the initial level h x the first actuator's limit
# mu_0(1) (the second stays 0.3), Theorem 4 + OP2, the paper's and the exact formulation
# (5 x 6 points x 2 = 60 tasks).  h and mu_0 enter the programs as cvxpy Parameters: each
# worker compiles once per variant and re-solves.
#   lmisafe study problems/studies/example1-h-umax.yaml --out ex1-grid
name: example1-h-umax
problems:
  - ../example1.yaml
grid:
  initial.h: "0.1:0.9:0.2"
  saturation.u_max[0]: [0.05, 0.1, 0.2, 0.3, 0.6, 1.2]
methods:
  - {label: paper, formulation: paper}
  - {label: exact, formulation: exact}
