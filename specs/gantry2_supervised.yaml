syncgen: 1
name: gantry2_supervised
description: >
  A two-motor gantry moving back and forth at 0.63 m/s, supervised: the generated step watches each
  motor's following error, the beam's racking (the difference of the two errors) and the scales'
  plausibility, and brakes both motors to rest if one trips. Linear axes: m, m/s, N, kg; 1 um scales.
sample_time: 1.0e-4                           # 10 kHz
axes:
  - {name: left, motion: linear, inertia: 12.0, torque_limit: 800}    # kg (moving mass share), N
  - {name: right, motion: linear, inertia: 12.0, torque_limit: 800}
sensors: {counts_per_unit: 1.0e6, counter_bits: 32, estimator: {type: observer, bandwidth: 600}}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control:
  C: [100, 100]
  law: {type: linear, K: 40}
  observer_gain: 2000
supervision:
  following_error: 1.0e-3                     # m: 1 mm, far above the moving error
  sync_error: 1.2e-5                          # m: the beam racks by 12 um
  count_jump: 400                             # counts in one sample: 3.2 m/s, past any real motion
  action: brake                               # -sat(12 kg x 20 1/s x v): |v| falls to 1% in 0.23 s
  sync_effort: {fraction: 0.2, time: 0.2}     # one motor 160 N harder than the other for 0.2 s: binding
simulation:
  duration: 3
  initial_position: [0, 0]
  # linear motors with cable chains: strong viscous drag; a stiff beam; a 20 N load change at 1 s
  plant: {inertia_scale: [1.15, 0.9], viscous: 200, coulomb: 15, coupling_stiffness: 2.0e6,
          load: [5, -5], step_disturbance: {at: 1.0, torque: [20, 0]}}
  # from rest at 0 to 0.5 m and back (0.25 - 0.25 cos 2 pi 0.4 t): 0.63 m/s at mid-stroke
  reference: {type: sine, amplitude: [0.25, 0.25], frequency: 0.4, offset: [0.25, 0.25],
              phase: [-1.5707963267948966, -1.5707963267948966]}
  uncertainty:
    inertia_scale: [0.8, 1.25]
    viscous: [150, 250]
    coulomb: [10, 20]
    load: [-20, 20]
    step_torque: [-20, 20]
    seed: 1
# the gantry's hand-picked gains leave every loop 40-42 deg of phase margin (verify's margins.*)
acceptance: {steady_state_error_max: 2.0e-5, sync_error_max: 5.0e-6, phase_margin_min: 35}     # moving, over the last second
