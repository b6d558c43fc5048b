# path: coupling.matrix @ 11
# hadamard does not exist for n = 3
syncgen: 1
name: bad_t
sample_time: 1.0e-4
axes:
  - {name: s1, inertia: 2.0e-3}
  - {name: s2, inertia: 2.0e-3}
  - {name: s3, inertia: 2.0e-3}
disturbance_observer: {gain: 2000}
coupling: {mode: sync, matrix: hadamard}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
