syncgen: 1
name: client_nolimit
description: >
  Black-box client, tracking (7) without torque limit, high gains: a start that is not
  bumpless would command about 1e3 N m at the first sample from a 5 rad error.
sample_time: 1.0e-4
axes:
  - {name: a1, inertia: 1.0e-3}
  - {name: a2, inertia: 1.0e-3}
  - {name: a3, inertia: 1.0e-3}
  - {name: a4, inertia: 1.0e-3}
disturbance_observer: {gain: 2000}
coupling: {mode: tracking}
control:
  C: 100
  law: {type: linear, K: 20}
  observer_gain: 2000
