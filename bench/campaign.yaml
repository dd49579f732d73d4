# The verdict campaign (bench/campaign.py) as a study: random stabilizable polytopic systems
# from the one generator (lmisafe.studies.generate), saturated with tight (0.3) and generous
# (3) limits and unsaturated (Corollary 5), at initial levels h from easy to beyond the
# geometric bound I ⊆ S (h = 1: infeasible for every method), OP2 and feasibility.
# 3 x 45 problems x 4 levels x 2 objectives = 1,080 tasks.
name: campaign
problems:
  - generate: {n_x: "1:5:1", n_u: "1:3:1", N: [1, 2, 4], seed: 0, u_max: 0.3}
  - generate: {n_x: "1:5:1", n_u: "1:3:1", N: [1, 2, 4], seed: 100, u_max: 3.0}
  - generate: {n_x: "1:5:1", n_u: "1:3:1", N: [1, 2, 4], seed: 200, saturation: false}
grid:
  initial.h: [0.01, 0.3, 0.9, 1.05]
methods:
  - {label: op2, objective: max-trace}
  - {label: feasibility, objective: feasibility}
