# path: control @ 12
# a non-scalar key
syncgen: 1
name: bad_yaml
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling: {mode: tracking}
control:
  ? [C, K]
  : [60, 20]
  law: {type: linear, K: 20}
  observer_gain: 2000
