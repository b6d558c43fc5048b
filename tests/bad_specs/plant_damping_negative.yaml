# expect: simulation.plant.damping[3]: must be >= 0, got -0.1
syncgen: 1
name: rig4
sample_time: 1.0e-4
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
  duration: 1
  plant: {load_inertia: 4.0e-4, stiffness: 50, damping: [0, 0, 0, -0.1]}  # <- error
  reference: {type: constant, value: [1, 2, 3, 4]}
acceptance: {settling_time_max: 1.5}
