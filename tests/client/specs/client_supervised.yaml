syncgen: 1
name: client_supervised
description: two axes on one beam, supervised; the black-box client loses a drive and checks the trip
sample_time: 1.0e-4
axes:
  - {name: a, motion: linear, inertia: 10.0, torque_limit: 600}
  - {name: b, motion: linear, inertia: 10.0, torque_limit: 600}
disturbance_observer: {gain: 300}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control:
  C: [100, 100]
  law: {type: linear, K: 40}
  observer_gain: 2000
supervision: {following_error: 2.0e-3, sync_error: 3.0e-5, action: brake, brake_rate: 20}
simulation:
  duration: 2
  reference: {type: sine, amplitude: [0.2, 0.2], frequency: 0.5, offset: [0.2, 0.2],
              phase: [-1.5707963267948966, -1.5707963267948966]}
  plant: {viscous: 150, coupling_stiffness: 1.0e6}
acceptance: {steady_state_error_max: 1.0e-4}
