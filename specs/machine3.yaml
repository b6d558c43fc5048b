syncgen: 1
name: machine3
description: >
  Three spindles that must turn together (3 is not a power of two, so no Hadamard matrix):
  synchronization error with the common-difference matrix, rows [1 1 1], [1 -1 0], [0 1 -1].
sample_time: 1.0e-4
axes:
  - {name: s1, inertia: 2.0e-3, torque_limit: 3.0}
  - {name: s2, inertia: 2.5e-3, torque_limit: 3.0}
  - {name: s3, inertia: 2.0e-3, torque_limit: 3.0}
# 17-bit encoders on the spindles (131072 counts/rev, direct drive). The observer's bandwidth trades
# tracking for ripple: at 300 rad/s the sine is tracked to 2.5e-4 rad (ripple 0.04 N m p-p), at 600 to
# 9e-5 rad (0.11 N m, 3.7% of the limit), at 1000 to 4.6e-5 rad (0.24 N m)
sensors: {counts_per_rev: 131072, counter_bits: 32, estimator: {type: observer, bandwidth: 600}}
coupling: {mode: coupled_error, matrix: common_difference, alpha: 0.5}
control:
  C: [60, 60, 60]
  law: {type: linear, K: 30}
  observer_gain: 1500
simulation:
  duration: 4
  plant: {inertia_scale: [1.3, 0.8, 1.1], viscous: 1.0e-3, coulomb: 0.01, load: [0.05, 0.02, 0.08]}
  reference: {type: sine, amplitude: [2, 2, 2], frequency: 0.5}
# these hand-picked gains leave every loop 39-45 deg of phase margin (verify's margins.*)
acceptance: {steady_state_error_max: 1.0e-4, sync_error_max: 1.0e-4, phase_margin_min: 35}
