# antenna2_double: the azimuth axis of a 7 m satellite ground-station antenna, driven by two motors
# through two pinions on one slewing-ring gear (a dual drive, as used against backlash). The drives
# hand over each pinion's position and velocity (their own resolver evaluation, over the fieldbus),
# so the controller is given exact position and velocity: no sensors section. double, 1 kHz.
#
# Where the numbers come from (datasheet-typical values; "typical", not one vendor's part):
#   motor      1.5 kW, 3000 rpm servo: rated 4.8 N m, peak 14.3 N m (3x), rotor 1.2e-3 kg m^2
#   gearing    planetary gearbox + pinion/ring, i = 1800 in all (10 deg/s slew at 3000 rpm),
#              efficiency ~0.85
#   structure  azimuth inertia of the dish, cabin and elevation assembly ~8000 kg m^2, half per drive
# The axes are each pinion's position referred to azimuth (rotary, rad of azimuth):
#   inertia per drive: 4000 + 1.2e-3 x 1800^2 = 4000 + 3900 ~ 7900 kg m^2
#   torque per drive: 14.3 x 1800 x 0.85 = 21900 N m
#   drive train + ring mesh between the two pinions ~1e7 N m/rad (locked-rotor mode ~8 Hz)
#   wind at 15 m/s on the 7 m dish: ~4 kN m about azimuth, shared unevenly; a 3 kN m gust at 1.2 s
# T: the mean of the two pinions (the pointing) and their difference (the wind-up between them).
syncgen: 1
name: antenna2_double
description: >
  Dual-pinion azimuth drive of a 7 m ground-station antenna: two 1.5 kW servos (i = 1800) on one
  slewing ring, positions and velocities handed over by the drives (no sensors section), double,
  1 kHz; synchronization error on the mean and the difference. Typical datasheet values;
  first-guess gains.
sample_time: 1.0e-3                             # 1 kHz
real: double
axes:
  - {name: az_a, inertia: 7900, torque_limit: 21900}   # kg m^2 and N m, referred to azimuth
  - {name: az_b, inertia: 7900, torque_limit: 21900}
disturbance_observer: {gain: 40}                # 1/s, first guess
coupling:
  mode: sync
  matrix: [[0.5, 0.5], [1, -1]]
control:                                        # first guess: ~1 Hz pointing loop
  C: 6
  law: {type: linear, K: 4}
  observer_gain: 30
simulation:
  duration: 3
  plant: {inertia_scale: [1.1, 0.95], viscous: 800, coulomb: 600, coupling_stiffness: 1.0e7,
          load: [1800, 2200], step_disturbance: {at: 1.2, torque: [1500, 1500]}}
  reference: {type: constant, value: 0.035}     # re-point by 2 deg to acquire the next satellite
  uncertainty:
    inertia_scale: [0.85, 1.2]
    viscous: [400, 1600]
    coulomb: [300, 1200]
    coupling_stiffness: [5.0e6, 2.0e7]
    load: [0, 4000]
    step_torque: [-3000, 3000]
    seed: 1
# on target within 1.2 s; pointing 2e-4 rad (0.011 deg, 1/20 of a Ku-band beam), the pinions'
# difference within 1e-4 rad, also after the gust
acceptance: {settling_time_max: 1.2, steady_state_error_max: 2.0e-4, sync_error_max: 1.0e-4}
