# The README's conservatism study: 1,000 random stabilizable polytopic systems with saturation
# (lmisafe.studies.generate: n_x 2-5, one input with mu_0 = 0.1, N = 2 or 4 vertices, 125
# seeds per size) x three variants maximizing the certified initial level h: the paper's LMIs
# (Theorem 4, bisection on h), the exact formulation (one SDP) and pd-sector (exact; a
# vertex-dependent sector matrix, never worse than Theorem 4).  3,000 tasks.
#   lmisafe study examples/study_conservatism_1000.yaml --out conservatism-1000
name: conservatism-1000
problems:
  - generate: {n_x: "2:5:1", n_u: 1, N: [2, 4], count: 125, seed: 1000, u_max: 0.1}
objective: max-h
methods:
  - {label: paper, method: theorem4, formulation: paper}
  - {label: exact, method: theorem4, formulation: exact}
  - {label: pd-sector, method: pd-sector, formulation: exact}
