# path: coupling.alpha @ 13
# T = [[1,2],[2,1]] is regular but S T has eigenvalue -1: Omega singular at alpha = 1
syncgen: 1
name: bad_t
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling:
  mode: coupled_error
  matrix: [[1, 2], [2, 1]]
  alpha: 1
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
