syncgen: 1
name: client_coupled_error
description: Black-box client, coupled error (11) with H4 and alpha 0.8, per-component gains, torque limited.
sample_time: 1.0e-4
axes:
  - {name: a1, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a2, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a3, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a4, inertia: 1.0e-3, torque_limit: 2.0}
disturbance_observer: {gain: [1000, 1200, 1500, 2000]}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control:
  C: [50, 60, 70, 80]
  law: {type: linear, K: [20, 25, 15, 20]}
  observer_gain: 2000
