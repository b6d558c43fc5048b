syncgen: 1
name: paper4_finite_time
description: >
  The paper's rig, motion tracking with the finite-time law K |sigma|^rho sign(sigma), rho = 0.5,
  linear inside a boundary layer (|sigma|^rho has an infinite gain at 0). The rig's encoder (2048
  counts per motor revolution after x4 decoding, gear 43) in a 16-bit counter that wraps, and a
  model-based observer of velocity and disturbance, as on the real machine.
sample_time: 28.5e-6
real: float
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 1.2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 1.2}
  - {name: q3, inertia: 1.0e-3, torque_limit: 1.2}
  - {name: q4, inertia: 1.0e-3, torque_limit: 1.2}
coupling: {mode: tracking}
control:
  C: [250, 100, 250, 330]
  law: {type: finite_time, K: 200, rho: 0.5, boundary_layer: 1.0}
  observer_gain: 2500
# a filtered difference (estimator: {type: difference, bandwidth: 2000}) with Table 3's DOB leaves this
# loop with a sample-time margin of 1.46 and an observer-gain margin of 1.09: the filter's lag is in
# the certificate. The observer estimates the disturbance too, in place of the DOB.
sensors: {counts_per_rev: 2048, gear: 43, counter_bits: 16, estimator: {type: observer, bandwidth: 200}}
simulation:
  duration: 3
  plant: {inertia_scale: [1.2, 0.85, 1.3, 0.9], viscous: 2.0e-3, coulomb: 0.02}
  reference: {type: constant, value: [1, 2, 3, 4]}
acceptance: {settling_time_max: 1.0, steady_state_error_max: 2.0e-4, sync_error_max: 1.0e-3}
