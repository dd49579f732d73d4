# Integrator windup (Åström & Murray, Feedback Systems, 2008, sec. 10.4, "Integrator
# windup"): an unstable first-order plant under a PI controller designed for the unsaturated
# nominal loop, x' = a x + sat(u), a in [0.5, 1] 1/s, |u| <= 1 N, y = x;
# u = -kp y - ki xc, xc' = y, with kp = 4.75, ki = 5 (the nominal a = 0.75 loop has its poles
# at -2 +- 1j; python-control: control.feedback(P * control.tf([4.75, 5], [1, 0]))).
# No controller can return from |x0| >= 1 at a = 1 (x' >= |x0| - 1 >= 0), so no certified h
# reaches 1.  Anti-windup: --set 'anti_windup={Ec: design}' (lmisafe compare shows both).
name: pi-windup
states: [{name: x, unit: m}]
inputs: [{name: u, unit: N}]
system:
  vertices:
    - {A: [[0.5]], B: [[1.0]]}
    - {A: [[1.0]], B: [[1.0]]}
saturation: {u_max: [1.0]}
output: {C: [[1.0]]}
controller:
  dynamic: {Ac: [[0.0]], Bc: [[1.0]], Cc: [[-5.0]], Dc: [[-4.75]]}
initial: {H: [[1.0]], h: 0.1}
safe: {S: [[1.0]], s: 4.0}
design: {objective: max-h}
