# sync6: the six print units of a shaftless narrow-web (250 mm) flexo label press: each unit's plate
# cylinder is driven directly (gearless, the sleeve mandrel on the motor shaft) by its own 750 W
# servo with a 23-bit absolute encoder; one web runs through all six, so the units must stay in
# register with each other. 16 kHz.
#
# Where the numbers come from (datasheet-typical values; "typical", not one vendor's part):
#   motor      750 W, 3000 rpm low inertia: rated 2.39 N m, peak 7.1 N m (3x), rotor 1.0e-4 kg m^2,
#              23-bit absolute encoder = 8388608 counts/rev (7.5e-7 rad a count)
#   cylinder   thin-wall aluminium print sleeve, 250 mm face, ~100 mm diameter, on a mandrel: ~2.1e-3 kg m^2;
#              units 3 and 5 (varnish, cold foil) carry heavier sleeves: ~2.3e-3 and 2.5e-3 kg m^2
#   drag       bearings, gear-driven anilox roll and doctor blade: ~0.3 N m load, 0.08 N m Coulomb,
#              1e-3 N m s/rad viscous at the plate cylinder
#   web        PP label stock 80 um x 250 mm, E ~1.5 GPa, 1.2 m spans: EA / L = 2.5e4 N/m; through the
#              nips' slip and at r = 50 mm about 20 N m/rad between neighbouring units (the plant's chain)
# Register: 50 um at the plate surface is 1e-3 rad; the spec asks 5 um (1e-4 rad) between units.
syncgen: 1
name: sync6
description: >
  Six print units of a shaftless narrow-web label press (750 W direct-drive servos, 23-bit encoders)
  on one web, 16 kHz; synchronization error with the common-difference matrix (common mode and the
  five neighbour differences: register). Typical datasheet values; first-guess gains.
sample_time: 62.5e-6                            # 16 kHz
axes:
  - {name: u1, inertia: 2.2e-3, torque_limit: 7.1}     # kg m^2 (rotor + sleeve), N m
  - {name: u2, inertia: 2.2e-3, torque_limit: 7.1}
  - {name: u3, inertia: 2.4e-3, torque_limit: 7.1}
  - {name: u4, inertia: 2.2e-3, torque_limit: 7.1}
  - {name: u5, inertia: 2.6e-3, torque_limit: 7.1}
  - {name: u6, inertia: 2.2e-3, torque_limit: 7.1}
disturbance_observer: {gain: 2000}              # 1/s, first guess
sensors:
  counts_per_rev: 8388608                       # 23-bit absolute
  counter_bits: 32                              # wraps every 512 turns: unwrapped by the controller
  estimator: {type: observer, bandwidth: 1000}  # rad/s, first guess
coupling: {mode: sync, matrix: common_difference}
control:                                        # first guess: ~25 Hz position loop
  C: 150
  law: {type: linear, K: 80}
  observer_gain: 1500
simulation:
  duration: 2
  plant: {inertia_scale: [1.1, 0.92, 1.15, 0.95, 1.2, 0.9], viscous: 1.0e-3, coulomb: 0.08,
          coupling_stiffness: 20, load: [0.30, 0.25, 0.35, 0.28, 0.40, 0.26],
          step_disturbance: {at: 0.8, torque: [0, 0, 0.5, 0, 0, 0]}}   # unit 3's doctor blade loaded
  # make-ready: the whole press jogs half a turn with all six units in register
  reference: {type: constant, value: 3.141592653589793}
  uncertainty:
    inertia_scale: [0.85, 1.3]
    viscous: [0.5e-3, 2.0e-3]
    coulomb: [0.04, 0.15]
    coupling_stiffness: [5, 50]
    load: [0.15, 0.5]
    step_torque: [-0.8, 0.8]
    seed: 1
acceptance: {settling_time_max: 0.3, steady_state_error_max: 5.0e-5, sync_error_max: 1.0e-4}
