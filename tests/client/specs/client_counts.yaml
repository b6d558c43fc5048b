syncgen: 1
name: client_counts
description: >
  Black-box client of step_counts: a 4-axis machine (synchronization error with H4) whose positions
  come from incremental encoders with 16-bit hardware counters that wrap, of different resolutions,
  axis a2 counting down; an observer estimates each axis's velocity and disturbance (the only
  disturbance compensation: no disturbance_observer section). Torque limited.
sample_time: 1.0e-4
axes:
  - {name: a1, inertia: 1.0e-3, torque_limit: 1.0}
  - {name: a2, inertia: 1.0e-3, torque_limit: 1.0}
  - {name: a3, inertia: 1.0e-3, torque_limit: 1.0}
  - {name: a4, inertia: 1.0e-3, torque_limit: 0.4}
coupling: {mode: sync, matrix: hadamard}
control:
  C: [50, 60, 70, 80]
  law: {type: linear, K: 20}
  observer_gain: 1500
sensors:
  counts_per_unit: [6000, 8000, 5000, 10000]
  counter_bits: 16
  direction: [1, -1, 1, 1]
  estimator: {type: observer, bandwidth: 300}
