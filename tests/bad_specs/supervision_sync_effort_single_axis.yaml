# expect: supervision.sync_effort: needs at least two axes
syncgen: 1
name: rig1
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 5}
coupling: {mode: tracking}
control:
  C: 250
  law: {type: linear, K: 6.5}
  observer_gain: 2500
supervision:
  following_error: 0.002
  sync_effort: {fraction: 0.3, time: 0.5}  # <- error
simulation:
  duration: 1
  reference: {type: constant, value: 1}
acceptance: {settling_time_max: 1.5}
