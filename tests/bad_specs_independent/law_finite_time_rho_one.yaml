# path: control.law.rho @ 13
# rho = 1 is the linear law, not finite-time (0 < rho < 1)
syncgen: 1
name: bad_law
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling: {mode: tracking}
control:
  C: [60, 60]
  law: {type: finite_time, K: 200, rho: 1}
  observer_gain: 2000
