# path: simulation.uncertainty.inertia_scale @ 17
# range written [high, low]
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
  uncertainty:
    inertia_scale: [1.4, 0.7]
