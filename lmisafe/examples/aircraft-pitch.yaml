# Aircraft pitch (the longitudinal short-period model of the Michigan/CMU "Control Tutorials
# for MATLAB": states angle of attack alpha [rad], pitch rate q [rad/s], pitch angle theta
# [rad]; input elevator deflection delta [rad], |delta| <= 0.35 rad, i.e. 20 degrees), with
# three aerodynamic coefficients each within +-10%: 2^3 = 8 vertices.  The initial set is
# narrow in q (H weights q^2 by 100): an example where the initial set is far from the shape
# of the safe set, on which max-h must not depend on the h written below (issue 26).
name: aircraft-pitch
states:
  - {name: alpha, unit: rad}
  - {name: q, unit: rad/s}
  - {name: theta, unit: rad}
inputs:
  - {name: delta, unit: rad}
system:
  parameters: {Za: [-0.3443, -0.2817], Mq: [-0.4686, -0.3834], Md: [0.01827, 0.02233]}
  A: [[Za, 56.7, 0], [-0.0139, Mq, 0], [0, 56.7, 0]]
  B: [[0.232], [Md], [0]]
saturation: {u_max: [0.35]}
initial: {H: [[1, 0, 0], [0, 100, 0], [0, 0, 1]], h: 0.01}
safe: {S: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], s: 1.0}
design: {method: theorem4, objective: max-h, formulation: exact}
