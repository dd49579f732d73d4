# The cart-pole of problems/cartpole.yaml with its specification as written: the safe set is
# the box |x| <= 1 m, |v| <= 2 m/s, |theta| <= 0.35 rad (20 degrees), |omega| <= 2 rad/s, and
# the initial set the box |x| <= 0.1 m, |v| <= 0.1 m/s, |theta| <= 0.05 rad, |omega| <= 0.1
# rad/s, scaled by sqrt(h) (issue 27).  cartpole.yaml writes the ellipsoids inscribed in the
# two boxes instead, which throws away their corners.  max-h gives the largest scale
# beta = sqrt(h) of the initial box (SATAW-Tool's figure of merit): 1.788, against 2.927 for
# the ellipsoids (whose initial set, inscribed in the box, is the smaller one).
name: cartpole-box
description: cart-pole, uncertain cart and pole masses, force limit 3 N, box specifications
states:
  - {name: x, unit: m}
  - {name: v, unit: m/s}
  - {name: theta, unit: rad}
  - {name: omega, unit: rad/s}
inputs:
  - {name: F, unit: N}
system:
  parameters: {M: [0.8, 1.2], m: [0.08, 0.12]}
  A:
    - [0, 1, 0, 0]
    - [0, 0, "-m*9.81/M", 0]
    - [0, 0, 0, 1]
    - [0, 0, "(M + m)*9.81/(M*0.5)", 0]
  B: [[0], ["1/M"], [0], ["-1/(M*0.5)"]]
saturation: {u_max: [3.0]}
initial: {box: [0.1, 0.1, 0.05, 0.1], h: 1.0}
safe: {box: [1.0, 2.0, 0.35, 2.0]}
design: {method: theorem4, objective: max-h, formulation: exact}
