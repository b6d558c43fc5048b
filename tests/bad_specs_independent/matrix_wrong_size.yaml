# path: coupling.matrix @ 12
# 3x3 matrix for 2 axes
syncgen: 1
name: bad_t
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling:
  mode: sync
  matrix: [[1, 1, 1], [1, -1, 0], [0, 1, -1]]
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
