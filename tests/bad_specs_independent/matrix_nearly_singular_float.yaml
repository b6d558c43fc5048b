# path: coupling.matrix @ 13
# condition number about 4e5 > 1e5 (float hard limit)
syncgen: 1
name: bad_t
sample_time: 1.0e-4
real: float
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling:
  mode: sync
  matrix: [[1, 1], [1, 1.00001]]
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
