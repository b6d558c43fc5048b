syncgen: 1
name: client_float3
description: >
  Black-box client, synchronization error (9) of three axes with the common_difference
  matrix, single precision, per-component C, torque limited.
real: float
sample_time: 1.0e-4
axes:
  - {name: a1, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a2, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a3, inertia: 1.0e-3, torque_limit: 2.0}
disturbance_observer: {gain: 1500}
coupling: {mode: sync, matrix: common_difference}
control:
  C: [50, 60, 70]
  law: {type: linear, K: 20}
  observer_gain: 1500
