# A cart-pole balanced upright, linearized about theta = 0 (point-mass pole on a massless
# rod of length l): x'' = (F - m g theta) / M, theta'' = ((M + m) g theta - F) / (M l).
# The cart mass M and the pole mass m are uncertain (intervals); the motor force is limited
# to |F| <= 3 N. Safe: the cart within 1 m of the centre and the pole within 0.35 rad
# (20 degrees) of upright, velocities within 2 m/s and 2 rad/s; initial: pole within 0.05 rad
# and cart within 0.1 m, at rest-ish. The entries depend on M only through 1/M and are
# multi-affine in (m, 1/M): the 4 corner vertices cover every (M, m) in the box.
name: cartpole
description: cart-pole, uncertain cart and pole masses, force limit 3 N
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
# I = {x'Hx <= h}: |x| <= 0.1 m, |v| <= 0.1 m/s, |theta| <= 0.05 rad, |omega| <= 0.1 rad/s
initial:
  H: [[100, 0, 0, 0], [0, 100, 0, 0], [0, 0, 400, 0], [0, 0, 0, 100]]
  h: 1.0
# S = {x'Sx <= s}: |x| <= 1 m, |v| <= 2 m/s, |theta| <= 0.35 rad, |omega| <= 2 rad/s
safe:
  S: [[1, 0, 0, 0], [0, 0.25, 0, 0], [0, 0, 8.1633, 0], [0, 0, 0, 0.25]]
  s: 1.0
design: {method: theorem4, objective: max-logdet, formulation: exact}
