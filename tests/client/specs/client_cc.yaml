syncgen: 1
name: client_cc
description: Black-box client, coupled control (35) with H4 and lambda 0.8, torque limited.
sample_time: 1.0e-4
axes:
  - {name: a1, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a2, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a3, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a4, inertia: 1.0e-3, torque_limit: 2.0}
disturbance_observer: {gain: 1500}
coupling: {mode: coupled_control, matrix: hadamard, lambda: 0.8}
control:
  C: 50
  law: {type: linear, K: 20}
  observer_gain: 1500
  sync: {C: 60, law: {type: linear, K: 15}, observer_gain: 1200}
