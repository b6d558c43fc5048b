# gantry2_8khz_17bit: a two-motor gantry: one beam carried by two ballscrew axes (X1 left, X2 right),
# each screw driven directly (bellows coupling, no gear) by a 400 W AC servo motor with a 17-bit
# absolute encoder, position loop closed in the controller at 8 kHz.
#
# Where the numbers come from (datasheet-typical values of a 400 W, 3000 rpm low-inertia AC servo
# and of a C7 ground ballscrew; "typical", not one vendor's part):
#   motor      rated 1.27 N m, peak 3.8 N m (3x rated), rotor 0.35e-4 kg m^2, 17-bit absolute
#              encoder = 131072 counts/rev
#   ballscrew  d = 16 mm, lead 10 mm, 1.0 m long: J = pi rho L d^4 / 32 = 0.50e-4 kg m^2;
#              coupling 0.10e-4 kg m^2; preload drag torque 0.05-0.1 N m
#   load       carriage + half the beam = 40 kg per side, reflected m (lead / 2 pi)^2 = 1.01e-4 kg m^2
#   total      0.35 + 0.50 + 0.10 + 1.01 = 1.96e-4 -> 2.0e-4 kg m^2 per axis (load/rotor ratio ~4.7)
# The axes are the screws' angles (rotary, rad at the motor shaft; gear 1: direct drive). The format
# has no lead key: 1 rad = lead / 2 pi = 1.5915 mm of carriage travel, one count = 4.79e-5 rad = 76 nm.
#   beam racking stiffness in the guides ~4e6 N/m at the carriage -> 4e6 x (0.01 / 2 pi)^2 = 10 N m/rad
#   the 20 mm move below is 2 screw turns = 4 pi rad; a 250 N process force is 0.4 N m at the motor.
syncgen: 1
name: gantry2_8khz_17bit
description: >
  Two-motor ballscrew gantry (X1/X2 on one beam), 400 W servos, 17-bit absolute encoders, direct
  drive on 10 mm lead screws, 8 kHz. Coupled error with H2 keeps the beam square while both ends
  track. Axis unit: rad of the screw (1 rad = 1.59 mm). Typical datasheet values; first-guess gains.
sample_time: 125.0e-6                           # 8 kHz
axes:
  - {name: x1, inertia: 2.0e-4, torque_limit: 3.8}     # kg m^2 (motor + screw + 40 kg reflected), N m (3x rated)
  - {name: x2, inertia: 2.0e-4, torque_limit: 3.8}
sensors:
  counts_per_rev: 131072                        # 17-bit absolute encoder, single turn
  gear: 1                                       # direct coupling to the screw
  counter_bits: 32                              # multi-turn position read as a 32-bit counter
  direction: [1, -1]                            # X2's motor is mounted mirrored
  estimator: {type: observer, bandwidth: 800}   # first guess; also compensates the disturbance (no DOB)
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.5}
control:                                        # first guess: ~30 Hz position loop
  C: [200, 200]
  law: {type: linear, K: 100}
  observer_gain: 1200
simulation:
  duration: 2.5
  # X1 carries the cable chain (heavier, pulled back by it); X2 has a lighter carriage
  plant: {inertia_scale: [1.12, 0.93], viscous: 1.5e-4, coulomb: 0.07, coupling_stiffness: 10,
          load: [0.04, -0.02], step_disturbance: {at: 1.0, torque: [0.4, 0.1]}}
  reference: {type: constant, value: [12.566370614359172, 12.566370614359172]}   # 20 mm move
  uncertainty:
    inertia_scale: [0.85, 1.3]
    viscous: [0.5e-4, 3.0e-4]
    coulomb: [0.03, 0.12]
    coupling_stiffness: [5, 20]
    load: [-0.08, 0.08]
    step_torque: [-0.6, 0.6]
    seed: 1
# in position 0.2 s after the move; hold 1 um (6.3e-4 rad) per side and 1 um racking, also after the
# 250 N process force at 1.0 s (the last second is 1.5 ... 2.5 s)
acceptance: {settling_time_max: 0.3, steady_state_error_max: 6.3e-4, sync_error_max: 6.3e-4}
