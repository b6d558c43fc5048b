syncgen: 1
name: client_tracking
description: Black-box client, tracking (7), 4 axes at 10 kHz, torque limited.
sample_time: 1.0e-4
axes:
  - {name: a1, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a2, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a3, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a4, inertia: 1.0e-3, torque_limit: 2.0}
disturbance_observer: {gain: 1500}
coupling: {mode: tracking}
control:
  C: 50
  law: {type: linear, K: 20}
  observer_gain: 1500
