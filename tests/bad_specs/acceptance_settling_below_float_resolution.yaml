# expect: acceptance.settling_time_max: axis q2 starts 1e-09 rad from its reference 2.000000001:
# expect: the settling band, 2% of the initial error the controller sees, is 0 rad, finer than the spacing of float numbers there (2.38e-07 rad)
syncgen: 1
name: rig4
sample_time: 1.0e-4
real: float
axes:
  - {name: q1, inertia: 1.0e-3}
  - {name: q2, inertia: 1.0e-3}
  - {name: q3, inertia: 1.0e-3}
  - {name: q4, inertia: 1.0e-3}
disturbance_observer: {gain: 2500}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control:
  C: [250, 100, 250, 330]
  law: {type: linear, K: 6.5}
  observer_gain: 2500
simulation:
  reference: {type: constant, value: [1, 2.000000001, 3, 4]}
  initial_position: [0, 2, 0, 0]
acceptance: {settling_time_max: 0.5}  # <- error
