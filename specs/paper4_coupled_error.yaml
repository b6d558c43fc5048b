syncgen: 1
name: paper4_coupled_error
description: >
  The paper's 4-axis rig (Tables 2-3), coupled error (11) with H4 and alpha = 0.8.
sample_time: 28.5e-6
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
  duration: 5
  plant: {inertia_scale: [1.2, 0.85, 1.3, 0.9], viscous: 2.0e-3, coulomb: 0.02,
          coupling_stiffness: 0.05, load: [0.01, 0, -0.01, 0],
          step_disturbance: {at: 3.0, torque: [0, 0, 0.2, 0]}}
  reference: {type: constant, value: [1, 2, 3, 4]}
acceptance: {settling_time_max: 1.5, steady_state_error_max: 1.0e-4, sync_error_max: 1.0e-3}
