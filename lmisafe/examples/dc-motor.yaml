# DC motor position loop (armature-controlled), states shaft angle theta [rad], speed omega
# [rad/s], armature current i [A]; input armature voltage V [V], |V| <= 12 V.  Parameters of
# the DC motor of the Control Tutorials for MATLAB and Simulink (University of Michigan,
# Carnegie Mellon, Detroit Mercy; ctms.engin.umich.edu, "DC Motor Speed: System Modeling"):
# J = 0.01 kg m^2, b = 0.1 N m s, K = Kt = Ke = 0.01 (N m/A = V s/rad), R = 1 ohm,
# L = 0.5 H, with the angle added as a state (its "DC Motor Position" page) and the rotor
# inertia uncertain by +-20 % (a load of unknown inertia on the shaft):
#   theta' = omega,  J omega' = -b omega + K i,  L i' = -K omega - R i + V.
# The entries depend on J only through 1/J (affine), so the two interval ends are the
# vertices.  Safe: |theta| <= pi rad, |omega| <= 2 rad/s, |i| <= 10 A (an ellipsoid with
# these semi-axes); initial: x'x <= h (max-h finds the largest h).
name: dc-motor
description: DC motor position loop, uncertain inertia, 12 V supply
states:
  - {name: theta, unit: rad}
  - {name: omega, unit: rad/s}
  - {name: i, unit: A}
inputs:
  - {name: V, unit: V}
system:
  parameters: {J: [0.008, 0.012]}
  A:
    - [0, 1, 0]
    - [0, "-0.1/J", "0.01/J"]
    - [0, -0.02, -2]
  B: [[0], [0], [2]]
saturation: {u_max: [12.0]}
initial: {H: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], h: 0.1}
safe: {S: [[0.10132118364233778, 0, 0], [0, 0.25, 0], [0, 0, 0.01]], s: 1.0}
design: {method: theorem4, objective: max-h, formulation: exact}
