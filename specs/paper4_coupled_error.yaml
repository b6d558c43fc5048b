syncgen: 1
name: paper4_coupled_error
description: >
  The paper's 4-axis rig, coupled error (11): Omega = I + alpha S H4, alpha = 0.8. The controller
  reads the rig's encoder counts (2048 per motor revolution after x4 decoding, gear 43: 7.13e-5 rad
  a count) and estimates velocity and disturbance with a model-based observer.
sample_time: 28.5e-6                          # the rig's 35 kHz loop
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 1.2}     # kg m^2, N m (the rig's drives)
  - {name: q2, inertia: 1.0e-3, torque_limit: 1.2}
  - {name: q3, inertia: 1.0e-3, torque_limit: 1.2}
  - {name: q4, inertia: 1.0e-3, torque_limit: 1.2}
sensors:                                      # raw 32-bit encoder counters in, velocity estimated inside
  counts_per_rev: 2048                        # per motor revolution, after x4 decoding
  gear: 43
  counter_bits: 32
  # the observer of position, velocity and disturbance replaces Table 3's velocity-based DOB (L_q = 2500):
  # at 200 rad/s it carries ~40x less quantization ripple into the torque than a filtered difference
  estimator: {type: observer, bandwidth: 200}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control:
  C: [250, 100, 250, 330]                     # Table 3, C_z (simulation)
  law: {type: linear, K: 6.5}                 # Table 3, K_z
  observer_gain: 2500                         # Table 3, L_z
simulation:
  duration: 5
  plant: {inertia_scale: [1.2, 0.85, 1.3, 0.9], viscous: 2.0e-3, coulomb: 0.02,
          coupling_stiffness: 0.05, load: [0.01, 0, -0.01, 0],
          step_disturbance: {at: 1.0, torque: [0, 0, 0.2, 0]}}
  reference: {type: constant, value: [1, 2, 3, 4]}
  uncertainty:                                # for syncgen verify --sweep N
    inertia_scale: [0.7, 1.4]
    viscous: [0, 5.0e-3]
    coulomb: [0, 0.05]
    coupling_stiffness: [0, 0.1]
    load: [-0.02, 0.02]
    step_torque: [-0.3, 0.3]
    seed: 1
# Table 3's gains through the coupled error leave every loop 38-43 deg of phase margin (verify's
# margins.*); `syncgen tune --settling-time 0.36` reaches 47 deg (README: from a requirement to gains)
acceptance: {settling_time_max: 1.5, steady_state_error_max: 1.0e-4, sync_error_max: 1.0e-3, phase_margin_min: 35}
