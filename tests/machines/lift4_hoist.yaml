# lift4_hoist: four drum hoists (stage machinery, point hoists) flying one 12 m lighting truss,
# tracking-only: each hoist follows the same height profile on its own (no coupling matrix); the
# truss ties neighbouring pick points together. Big inertia, 2 kHz, incremental encoders on the
# motors read by 16-bit hardware counters.
#
# Where the numbers come from (datasheet-typical values; "typical", not one vendor's part):
#   motor      3 kW, 2000 rpm servo with holding brake: rated 14.3 N m, peak 43 N m (3x),
#              rotor + brake 6.0e-3 kg m^2; 1024-line incremental encoder = 4096 counts/rev after x4
#   gearbox    helical-bevel, i = 40, efficiency ~0.95, input inertia ~1e-3 kg m^2
#   drum       300 mm diameter (r = 0.15 m), J ~1.5 kg m^2
#   load       truss 600 kg + lights 400 kg = 1000 kg, ~250 kg per pick point (uneven: 230 ... 285 kg)
# The axes are the drums (rotary, rad; gear 40 motor turns per drum turn; 1 rad = 0.15 m of rope):
#   inertia at the drum: (6.0e-3 + 1e-3) x 40^2 + 1.5 + 250 x 0.15^2 = 11.2 + 1.5 + 5.6 ~ 18 kg m^2
#   torque at the drum: 43 x 40 x 0.95 = 1634 -> 1600 N m; gravity 250 x 9.81 x 0.15 = 368 N m
#   one count = 2 pi / (4096 x 40) = 3.8e-5 rad = 5.8 um of rope; at 3000 rpm a 16-bit counter sees
#   102 counts a sample, far below its 32768
#   truss + ropes between neighbouring pick points ~1e5 N/m -> 1e5 x 0.15^2 = 2250 N m/rad (2.5 Hz bounce)
# Positive q lifts: gravity is a positive load.
syncgen: 1
name: lift4_hoist
description: >
  Four 3 kW drum hoists (gear 40, 300 mm drums, 1024-line encoders on 16-bit counters) flying one
  truss at 2 kHz, each tracking the same height reference on its own (tracking mode). Axis unit:
  rad of the drum (1 rad = 150 mm of rope). Typical datasheet values; first-guess gains.
sample_time: 500.0e-6                           # 2 kHz
axes:
  - {name: h1, inertia: 18, torque_limit: 1600}        # kg m^2 at the drum, N m at the drum
  - {name: h2, inertia: 18, torque_limit: 1600}
  - {name: h3, inertia: 18, torque_limit: 1600}
  - {name: h4, inertia: 18, torque_limit: 1600}
disturbance_observer: {gain: 60}                # 1/s, first guess
sensors:
  counts_per_rev: 4096                          # 1024 lines x4, per motor turn
  gear: 40                                      # motor turns per drum turn
  counter_bits: 16                              # the drive's 16-bit encoder counter: it wraps
  estimator: {type: difference, bandwidth: 150} # filtered backward difference, rad/s, first guess
coupling: {mode: tracking}
control:                                        # first guess: ~2 Hz position loop, soft for the truss
  C: 10
  law: {type: linear, K: 15}
  observer_gain: 60
simulation:
  duration: 3
  plant: {inertia_scale: [1.05, 1.12, 0.96, 1.08], viscous: 5, coulomb: 30, coupling_stiffness: 2250,
          load: [340, 420, 390, 330], step_disturbance: {at: 1.5, torque: [0, 60, 0, 0]}}  # a 40 kg lamp on h2
  reference: {type: constant, value: 1.0}       # raise the truss 150 mm
  uncertainty:
    inertia_scale: [0.9, 1.25]
    viscous: [2, 10]
    coulomb: [15, 60]
    coupling_stiffness: [1000, 5000]
    load: [300, 450]
    step_torque: [-80, 80]
    seed: 1
# in position within 1.5 s; each hoist to 0.3 mm (2e-3 rad), the truss level to 0.45 mm (3e-3 rad)
acceptance: {settling_time_max: 1.5, steady_state_error_max: 2.0e-3, sync_error_max: 3.0e-3}
