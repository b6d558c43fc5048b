# path: sensors.estimator.bandwidth @ 17
# the estimator's bandwidth has no default: it is the design choice of the velocity estimate
syncgen: 1
name: bad_sim
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling: {mode: tracking}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
sensors:
  counts_per_unit: 14016
  estimator: {type: difference}
