# expect: coupling.matrix: 'hadamard' (Sylvester) needs a power-of-two number of axes, got 3
syncgen: 1
name: rig4
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3}
  - {name: q2, inertia: 1.0e-3}
  - {name: q3, inertia: 1.0e-3}
disturbance_observer: {gain: 2500}
coupling: {mode: sync, matrix: hadamard}  # <- error
control:
  C: [250, 100, 250]
  law: {type: linear, K: 6.5}
  observer_gain: 2500
simulation:
  duration: 1
  reference: {type: constant, value: [1, 2, 3]}
acceptance: {settling_time_max: 1.5}
