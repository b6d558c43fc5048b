# expect: supervision.brake_rate: the default brake_rate (20 1/s): brake_rate x sample_time = 1 > 0.5
# expect: give a smaller supervision.brake_rate
syncgen: 1
name: rig4
sample_time: 0.05
axes:
  - {name: q1, inertia: 1.0e-3}
  - {name: q2, inertia: 1.0e-3}
  - {name: q3, inertia: 1.0e-3}
  - {name: q4, inertia: 1.0e-3}
disturbance_observer: {gain: 5}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control:
  C: 1
  law: {type: linear, K: 1}
  observer_gain: 5
supervision:  # <- error
  following_error: 0.002
simulation:
  duration: 1
  reference: {type: constant, value: [1, 2, 3, 4]}
