# path: control.C @ 12
# per-axis values written as a mapping by axis name
syncgen: 1
name: bad_c
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling: {mode: tracking}
control:
  C: {q1: 60, q2: 60}
  law: {type: linear, K: 20}
  observer_gain: 2000
