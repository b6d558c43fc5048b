syncgen: 1
name: gantry2
description: >
  A gantry: two linear motors drive one beam. Coupled error with H2 keeps the beam square
  (e1 - e2 -> 0) while both ends track. Linear axes: m, m/s, N, kg; 1 um linear scales.
sample_time: 1.0e-4                           # 10 kHz
axes:
  - {name: left, motion: linear, inertia: 12.0, torque_limit: 800}    # kg (moving mass share), N
  - {name: right, motion: linear, inertia: 12.0, torque_limit: 800}
# a 1 um linear scale on each motor, read as a 32-bit counter; the observer estimates velocity and the
# disturbance (the beam's load, friction) from the counts and the applied force, in place of a DOB
sensors: {counts_per_unit: 1.0e6, counter_bits: 32, estimator: {type: observer, bandwidth: 300}}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control:
  C: [40, 40]
  law: {type: linear, K: 15}
  observer_gain: 800
simulation:
  duration: 4
  plant: {inertia_scale: [1.15, 0.9], viscous: 40, coulomb: 15, coupling_stiffness: 2.0e4,
          load: [0, 0], step_disturbance: {at: 2.0, torque: [150, 0]}}
  reference: {type: constant, value: [0.5, 0.5]}
# these hand-picked gains leave every loop 40-42 deg of phase margin (verify's margins.*);
# `syncgen tune specs/gantry2.yaml --bandwidth 1` reaches 48 deg (README: from a requirement to gains)
acceptance: {settling_time_max: 1.0, steady_state_error_max: 1.0e-5, sync_error_max: 1.0e-5, phase_margin_min: 35}
