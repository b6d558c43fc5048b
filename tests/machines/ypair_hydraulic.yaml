# ypair_hydraulic: the Y1/Y2 axes of a 100 t, 3 m hydraulic press brake: two cylinders, one at each
# end of the ram, closed-loop on a linear scale each, synchronized so that the ram stays parallel to
# the bed (coupled control: a tracking loop per cylinder plus a sync loop on the mean and the
# difference, so a lost cylinder loop is held by the other). 1 kHz, as press-brake CNCs run.
#
# Where the numbers come from (datasheet-typical values; "typical", not one vendor's part):
#   ram        ~3000 kg for a 100 t x 3 m press brake; each cylinder carries half, plus piston, rod and
#              the oil column: ~1600 kg per axis
#   force      the proportional valve's force authority in positioning, not the 500 kN tonnage: a
#              first-order valve is not part of the plant model, so its slowness is stood in for by a
#              low force limit of 40 kN per cylinder (a net 24 kN upwards against gravity: 15 m/s^2)
#   scale      1 um incremental linear scale on each side = 1.0e6 counts/m
#   friction   cylinder seals ~2 kN Coulomb, oil + seals ~3e4 N s/m viscous
#   ram        torsion/bending between the two cylinders ~2e7 N/m
# Positive q is down (the ram descends): gravity pulls towards positive q, a negative load (15.7 kN).
# The reference is the bending stroke: from the top, down 60 mm and back at 0.5 Hz (0.094 m/s at
# mid-stroke); at 1.0 s (bottom) the sheet resists, off centre (12 kN on Y1, 6 kN on Y2).
syncgen: 1
name: ypair_hydraulic
description: >
  Press brake Y1/Y2: two hydraulic cylinders on one 3000 kg ram, 1 um scales, 1 kHz; coupled control
  (tracking loop + sync loop on mean and difference, H2), the valves' force authority as the limit.
  Linear axes (m, N, kg), positive down. Typical datasheet values; first-guess gains.
sample_time: 1.0e-3                             # 1 kHz
axes:
  - {name: y1, motion: linear, inertia: 1600, torque_limit: 40000}   # kg, N
  - {name: y2, motion: linear, inertia: 1600, torque_limit: 40000}
sensors:
  counts_per_unit: 1.0e6                        # 1 um scale, counts/m
  counter_bits: 32
  estimator: {type: observer, bandwidth: 150}   # rad/s, first guess; compensates the disturbance (no DOB)
coupling: {mode: coupled_control, matrix: hadamard, lambda: 0.5}
control:                                        # first guess: tracking ~3 Hz, sync loop twice as stiff
  C: 20
  law: {type: linear, K: 10}
  observer_gain: 100
  sync:
    C: 40
    law: {type: linear, K: 20}
    observer_gain: 150
simulation:
  duration: 3
  plant: {inertia_scale: [1.06, 0.96], viscous: 3.0e4, coulomb: 2000, coupling_stiffness: 2.0e7,
          load: [-15700, -15300], step_disturbance: {at: 1.0, torque: [12000, 6000]}}
  # q = 0.03 - 0.03 cos(2 pi 0.5 t): from rest at the top, 60 mm down at 1 s, back up at 2 s
  reference: {type: sine, amplitude: 0.03, frequency: 0.5, offset: 0.03, phase: -1.5707963267948966}
  uncertainty:
    inertia_scale: [0.9, 1.15]
    viscous: [1.5e4, 6.0e4]
    coulomb: [1000, 4000]
    coupling_stiffness: [1.0e7, 4.0e7]
    load: [-16500, -14500]
    step_torque: [0, 15000]
    seed: 1
# while moving, over the last second: following error 0.1 mm, ram parallelism 0.05 mm; a lost
# cylinder loop (fault tolerance) back within 0.1 mm in 0.5 s
acceptance: {steady_state_error_max: 1.0e-4, sync_error_max: 5.0e-5, recovery_time_max: 0.5}
