# press3_float: a three-column servo press: one platen (with the upper die) lifted by three
# electromechanical cylinders (planetary roller screws, lead 10 mm) set at 120 deg on a circle,
# each driven directly by a 2 kW servo motor with a 20-bit absolute encoder; 4 kHz; the controller
# runs in single precision (real: float) on an FPU-only target.
#
# Where the numbers come from (datasheet-typical values; "typical", not one vendor's part):
#   motor      2 kW, 2000 rpm, medium inertia: rated 9.55 N m, peak 28.6 N m, rotor 4.0e-3 kg m^2,
#              20-bit absolute encoder = 1048576 counts/rev
#   screw      planetary roller screw d = 40 mm, lead 10 mm, 0.6 m: J = 1.2e-3 kg m^2; efficiency ~0.9
#   platen     platen 1200 kg + upper die 600 kg = 1800 kg, 600 kg per cylinder (5.9 kN of gravity)
# The axes are the cylinders' rods (linear, m, N, kg). Reflected to the rod, a rotary inertia J counts
# as J (2 pi / lead)^2 = J x 3.95e5 kg: motor 1580 kg + screw 470 kg + platen share 600 kg ~ 2650 kg.
#   force limit 28.6 N m x 2 pi / 0.01 m x 0.9 = 16.2 kN per cylinder (a ~5 t press), gravity 36% of it
#   encoder    1048576 counts per 10 mm = 1.048576e8 counts/m (9.5 nm a count); float resolves
#              1.9e-9 m at the 20 mm stroke, below one count
#   friction   roller screw + guides ~400 N Coulomb, ~2000 N s/m viscous referred to the rod
#   platen     tilt stiffness between neighbouring cylinders ~2e7 N/m
# Positive q is up: gravity is a positive load (it pulls towards negative q).
# T: the platen's height and its two tilts (x R, m): a plane z = h + a x + b y through the three
# cylinder tops at angles 0, 120, 240 deg on radius R; rows h, a R, b R (orthogonal rows, cond 1.41).
syncgen: 1
name: press3_float
description: >
  Three-column servo press: three roller-screw cylinders (2 kW servos, 20-bit encoders, lead 10 mm)
  lift one 1800 kg platen; coupled error on the platen's height and two tilts; float, 4 kHz.
  Linear axes (m, N, kg). Typical datasheet values; first-guess gains.
sample_time: 250.0e-6                           # 4 kHz
real: float
axes:
  - {name: c1, motion: linear, inertia: 2650, torque_limit: 16200}   # kg reflected, N
  - {name: c2, motion: linear, inertia: 2650, torque_limit: 16200}
  - {name: c3, motion: linear, inertia: 2650, torque_limit: 16200}
disturbance_observer: {gain: 300}               # 1/s, first guess
sensors:
  counts_per_unit: 1.048576e8                   # 20-bit per 10 mm lead, counts/m
  counter_bits: 32
  estimator: {type: pll, bandwidth: 250}        # rad/s, first guess
coupling:
  mode: coupled_error
  matrix: [[0.3333333333333333, 0.3333333333333333, 0.3333333333333333],
           [0.6666666666666666, -0.3333333333333333, -0.3333333333333333],
           [0, 0.5773502691896258, -0.5773502691896258]]
  alpha: 0.5
control:                                        # first guess: ~6 Hz position loop
  C: 40
  law: {type: linear, K: 20}
  observer_gain: 300
simulation:
  duration: 2.5
  # the die sits off centre (c3 carries more); at 1.0 s the upper die meets the part's ejector:
  # 8 kN more, unevenly shared
  plant: {inertia_scale: [1.05, 0.94, 1.12], viscous: 2000, coulomb: 400, coupling_stiffness: 2.0e7,
          load: [5900, 5400, 6400], step_disturbance: {at: 1.0, torque: [4000, 1500, 2500]}}
  reference: {type: constant, value: 0.02}      # lift the platen 20 mm off the die
  uncertainty:
    inertia_scale: [0.9, 1.2]
    viscous: [1000, 4000]
    coulomb: [200, 800]
    coupling_stiffness: [1.0e7, 4.0e7]
    load: [4500, 7500]
    step_torque: [0, 5000]
    seed: 1
# in position within 0.5 s; platen height to 20 um and parallel (spread of the three cylinders) to 20 um,
# also after the 8 kN load change at 1.0 s (the last second is 1.5 ... 2.5 s)
acceptance: {settling_time_max: 0.5, steady_state_error_max: 2.0e-5, sync_error_max: 2.0e-5}
