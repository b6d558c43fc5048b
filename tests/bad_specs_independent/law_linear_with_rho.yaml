# path: control.law.rho @ 13
# rho left over after switching the law to linear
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
  law: {type: linear, K: 20, rho: 0.5}
  observer_gain: 2000
