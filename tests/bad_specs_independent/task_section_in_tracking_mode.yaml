# path: task @ 11
# a task section left in after switching to tracking
syncgen: 1
name: bad_mode
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling: {mode: tracking}
task:
  matrix: [[0.5, 0.5], [1, -1]]
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
