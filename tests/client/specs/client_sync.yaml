syncgen: 1
name: client_sync
description: Black-box client, synchronization error (9) with H4, per-component C, torque limited.
sample_time: 1.0e-4
axes:
  - {name: a1, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a2, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a3, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a4, inertia: 1.0e-3, torque_limit: 2.0}
disturbance_observer: {gain: 1500}
coupling: {mode: sync, matrix: hadamard}
control:
  C: [50, 60, 70, 80]
  law: {type: linear, K: 20}
  observer_gain: 1500
