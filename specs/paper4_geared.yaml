syncgen: 1
name: paper4_geared
description: >
  The paper's 4-axis rig, coupled error (11), with what the rigid plant leaves out: each motor drives its
  load through a 43:1 planetary gearhead and a steel shaft, so the validation plant is a two-mass drive
  per axis (motor side, load side, a compliant transmission between them), read by the encoder on the
  motor (2048 counts per motor revolution after x4 decoding: 7.13e-5 rad a count at the output).
sample_time: 28.5e-6                          # the rig's 35 kHz loop
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 1.2}     # kg m^2, N m at the gear's output
  - {name: q2, inertia: 1.0e-3, torque_limit: 1.2}
  - {name: q3, inertia: 1.0e-3, torque_limit: 1.2}
  - {name: q4, inertia: 1.0e-3, torque_limit: 1.2}
sensors:
  counts_per_rev: 2048
  gear: 43
  counter_bits: 32
  estimator: {type: observer, bandwidth: 200}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control:
  C: [250, 100, 250, 330]                     # Table 3, C_z (simulation)
  law: {type: linear, K: 6.5}                 # Table 3, K_z
  observer_gain: 2500                         # Table 3, L_z
simulation:
  duration: 5
  plant:
    inertia_scale: [1.2, 0.85, 1.3, 0.9]      # true inertia 1.2e-3, 0.85e-3, 1.3e-3, 0.9e-3 kg m^2
    viscous: 2.0e-3
    coulomb: 0.02
    coupling_stiffness: 0.05
    load: [0.01, 0, -0.01, 0]
    step_disturbance: {at: 1.0, torque: [0, 0, 0.2, 0]}
    # Everything reflected to the output (x 43^2 = 1849 for an inertia). The motor side: a rotor and the
    # gearhead's input stage of 3.0 g cm^2 = 3.0e-7 kg m^2, x 1849 = 5.55e-4 kg m^2; the load is the rest of
    # each axis's true inertia (1.2e-3 - 5.55e-4 = 6.45e-4, and so on).
    load_inertia: [6.45e-4, 2.95e-4, 7.45e-4, 3.45e-4]
    # The transmission: a steel shaft of 12 mm, 120 mm long, k = G (pi d^4 / 32) / L = 79e9 x 2.04e-9 / 0.12
    # = 1340 N m/rad, in series with the gearhead's output stiffness (about 5000 N m/rad): 1000 N m/rad.
    # First resonance sqrt(k (J_m + J_l) / (J_m J_l)): 282 Hz (q3) to 363 Hz (q2); anti-resonance
    # sqrt(k / J_l): 184 Hz (q3) to 293 Hz (q2); 6.5 to 7.4 times the loops' crossovers (38-53 Hz).
    stiffness: 1000
    # The gearhead's lubricant and the shaft's couplings damp the twist: d = 2 zeta omega_r / (1/J_m + 1/J_l)
    # for zeta = 5% at q1 (omega_r 1831 rad/s, 1/J_m + 1/J_l = 3352 /kg m^2): 0.055 N m s/rad (5-6% on every
    # axis). verify's resonance.* checks need it: with d = 0.03 (3%) the resonance peaks bring q1's and q3's
    # loops against the compliant plant to Ms 2.4 and 3.0 (> 2), though the resonance is 7 times the crossover:
    # the observer keeps the loop's gain near -10 dB far above its crossover.
    damping: 0.055
    encoder: motor
  reference: {type: constant, value: [1, 2, 3, 4]}
acceptance: {settling_time_max: 1.5, steady_state_error_max: 1.0e-4, sync_error_max: 1.0e-3, phase_margin_min: 35}
