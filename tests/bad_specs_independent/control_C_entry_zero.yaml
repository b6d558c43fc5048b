# path: control.C[1] @ 12
# one slope left at zero
syncgen: 1
name: bad_c
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling: {mode: tracking}
control:
  C: [60, 0]
  law: {type: linear, K: 20}
  observer_gain: 2000
