syncgen: 1
name: paper4_slow_sync
description: >
  Gains where C matters, synchronization error e_s = H4 e with a slow common mode (C = 5) and fast differences (C = 50): the axes settle together.
sample_time: 28.5e-6                          # the rig's 35 kHz loop
axes:
  - {name: q1, inertia: 1.0e-3}
  - {name: q2, inertia: 1.0e-3}
  - {name: q3, inertia: 1.0e-3}
  - {name: q4, inertia: 1.0e-3}
disturbance_observer: {gain: 2500}            # Table 3, L_q
coupling: {mode: sync, matrix: hadamard}
control:
  C: [5, 50, 50, 50]                          # common mode slow, the three differences fast
  law: {type: linear, K: 6.5}
  observer_gain: 2500
simulation:
  duration: 5
  plant: {inertia_scale: [1.2, 0.85, 1.3, 0.9], viscous: 2.0e-3, coulomb: 0.02,
          coupling_stiffness: 0.05, load: [0.01, 0, -0.01, 0],
          step_disturbance: {at: 1.0, torque: [0, 0, 0.2, 0]}}
  reference: {type: constant, value: [1, 2, 3, 4]}
acceptance: {settling_time_max: 1.5, steady_state_error_max: 1.0e-4, sync_error_max: 1.0e-3}
