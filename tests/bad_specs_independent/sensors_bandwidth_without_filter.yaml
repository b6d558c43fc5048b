# path: simulation.sensors.bandwidth @ 16
# bandwidth only applies with velocity: filtered_difference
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
simulation:
  sensors: {encoder_counts_per_rad: 14016, bandwidth: 2000}
