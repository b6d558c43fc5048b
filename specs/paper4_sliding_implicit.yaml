syncgen: 1
name: paper4_sliding_implicit
description: >
  The paper's rig in coupled error with the sliding-mode law U sgn(sigma) discretized implicitly
  (Acary & Brogliato 2010): Psi is the one value in U sgn(sigma[k+1]) that the step's exact one-step
  prediction of sigma admits, U sat(sigma / (beta U)) with beta = Ts (1 + C Ts / 2). No boundary
  layer and no numerical chattering: inside |sigma| <= beta U the law is deadbeat, and the torque
  settles to the equivalent control instead of switching by 2 U at the sample rate.
sample_time: 28.5e-6
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 10}
  - {name: q2, inertia: 1.0e-3, torque_limit: 10}
  - {name: q3, inertia: 1.0e-3, torque_limit: 10}
  - {name: q4, inertia: 1.0e-3, torque_limit: 10}
disturbance_observer: {gain: 2500}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control:
  C: [250, 100, 250, 330]
  law: {type: sliding, U: 2000, discretization: implicit}
  observer_gain: 2500
simulation:
  duration: 3
  plant: {inertia_scale: [1.2, 0.85, 1.3, 0.9], viscous: 2.0e-3, coulomb: 0.02, coupling_stiffness: 0.05}
  reference: {type: constant, value: [1, 2, 3, 4]}
acceptance: {settling_time_max: 1.5, steady_state_error_max: 1.0e-4, sync_error_max: 1.0e-3}
