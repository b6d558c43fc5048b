syncgen: 1
name: paper4_finite_time
description: >
  The paper's rig, motion tracking with the finite-time law K |sigma|^rho sign(sigma), rho = 0.5,
  linear inside a boundary layer (|sigma|^rho has an infinite gain at 0). Rig's encoder and a
  filtered-difference velocity estimate as on the real machine.
sample_time: 28.5e-6
real: float
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 5}
  - {name: q2, inertia: 1.0e-3, torque_limit: 5}
  - {name: q3, inertia: 1.0e-3, torque_limit: 5}
  - {name: q4, inertia: 1.0e-3, torque_limit: 5}
disturbance_observer: {gain: 2500}
coupling: {mode: tracking}
control:
  C: [250, 100, 250, 330]
  law: {type: finite_time, K: 200, rho: 0.5, boundary_layer: 1.0}
  observer_gain: 2500
simulation:
  duration: 3
  plant: {inertia_scale: [1.2, 0.85, 1.3, 0.9], viscous: 2.0e-3, coulomb: 0.02}
  reference: {type: constant, value: [1, 2, 3, 4]}
  sensors: {encoder_counts_per_rad: 14016, velocity: filtered_difference, bandwidth: 2000}
acceptance: {settling_time_max: 1.0, steady_state_error_max: 2.0e-4, sync_error_max: 1.0e-3}
