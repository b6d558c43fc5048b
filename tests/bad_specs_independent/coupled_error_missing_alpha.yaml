# path: coupling.alpha @ 10
# missing required alpha: line of the enclosing mapping
syncgen: 1
name: bad_mode
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling: {mode: coupled_error, matrix: hadamard}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
