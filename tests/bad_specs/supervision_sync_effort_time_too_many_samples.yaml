# expect: supervision.sync_effort.time: 1e+06 s is 1e+10 samples; at most 2^24
syncgen: 1
name: rig4
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 5}
  - {name: q2, inertia: 1.0e-3, torque_limit: 5}
  - {name: q3, inertia: 1.0e-3, torque_limit: 5}
  - {name: q4, inertia: 1.0e-3, torque_limit: 5}
disturbance_observer: {gain: 2500}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control:
  C: [250, 100, 250, 330]
  law: {type: linear, K: 6.5}
  observer_gain: 2500
supervision:
  following_error: 0.002
  sync_effort:
    fraction: 0.3
    time: 1.0e+6  # <- error
simulation:
  duration: 1
  reference: {type: constant, value: [1, 2, 3, 4]}
acceptance: {settling_time_max: 1.5}
