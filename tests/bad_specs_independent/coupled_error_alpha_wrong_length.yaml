# path: coupling.alpha @ 13
# per-axis alpha with 4 entries for 2 axes
syncgen: 1
name: bad_mode
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling:
  mode: coupled_error
  matrix: hadamard
  alpha: [0.8, 0.8, 0.8, 0.8]
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
