# A nominal (N = 1, Remark 4) double integrator without saturation: Corollary 5 co-design.
name: nominal-double-integrator
system:
  A: [[0, 1], [0, 0]]
  B: [[0], [1]]
initial: {H: [[1, 0], [0, 1]], h: 0.25}
safe: {S: [[1, 0], [0, 1]], s: 1.0}
design: {objective: max-trace, formulation: paper, input_bound: 10}
