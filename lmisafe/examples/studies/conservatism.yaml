# Conservatism study: the paper's LMIs (Theorem 4) vs the exact formulation vs pd-sector (a
# vertex-dependent sector matrix, never worse), on 12 random stabilizable polytopic systems
# with saturation (n_x 2-4, one input with mu_0 = 0.1, two vertices; lmisafe.studies.generate),
# each variant maximizing the certified initial level h (36 tasks, well under a minute here).
#   lmisafe study problems/studies/conservatism.yaml --out conservatism
name: conservatism
problems:
  - generate: {n_x: "2:4:1", n_u: 1, N: 2, count: 4, seed: 0, u_max: 0.1}
objective: max-h
methods:
  - {label: paper, method: theorem4, formulation: paper}
  - {label: exact, method: theorem4, formulation: exact}
  - {label: pd-sector, method: pd-sector, formulation: exact}
