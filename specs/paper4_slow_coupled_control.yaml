syncgen: 1
name: paper4_slow_coupled_control
description: >
  Gains where C matters: the slow tracking loop of paper4_slow_tracking plus a stronger sync loop (C = 50 on the differences, K = 30) coupled at the control input.
sample_time: 28.5e-6                          # the rig's 35 kHz loop
axes:
  - {name: q1, inertia: 1.0e-3}
  - {name: q2, inertia: 1.0e-3}
  - {name: q3, inertia: 1.0e-3}
  - {name: q4, inertia: 1.0e-3}
disturbance_observer: {gain: 2500}            # Table 3, L_q
coupling: {mode: coupled_control, matrix: hadamard, lambda: 0.8}
control:
  C: [5, 2, 5, 6.6]                           # the paper's C / 50: here C sets the settling time
  law: {type: linear, K: 6.5}
  observer_gain: 2500
  sync: {C: [5, 50, 50, 50], law: {type: linear, K: 30}}
simulation:
  duration: 5
  plant: {inertia_scale: [1.2, 0.85, 1.3, 0.9], viscous: 2.0e-3, coulomb: 0.02,
          coupling_stiffness: 0.05, load: [0.01, 0, -0.01, 0],
          step_disturbance: {at: 1.0, torque: [0, 0, 0.2, 0]}}
  reference: {type: constant, value: [1, 2, 3, 4]}
acceptance: {settling_time_max: 1.5, steady_state_error_max: 1.0e-4, sync_error_max: 1.0e-3}
