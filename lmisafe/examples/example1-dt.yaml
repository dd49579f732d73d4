# Example 1 of Lacerda & Silva sampled with a zero-order hold, T = 0.1 (one vertex: the ZOH
# is exact).  Regenerate with: lmisafe discretize problems/example1.yaml --step 0.1 --out ...
name: example1-dt
system:
  vertices:
    - A: [[1.0818391658927862, 0.0707282605234693], [-0.040416148870553885, 0.9403826448458475]]
      B: [[0.10758501516229446, 0.10758501516229446], [0.09499916326631419, 0.09499916326631419]]
time: {kind: discrete, step: 0.1}
saturation: {u_max: [0.3, 0.3]}
initial: {H: [[1, 0], [0, 1]], h: 0.16}
safe: {S: [[1, 0], [0, 1]], s: 1.0}
design: {method: dt-theorem4, objective: max-trace}
