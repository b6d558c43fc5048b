# path: simulation.events[1].axis @ 18
# axis counted from 1: index 2 of 2 axes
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
  events:
    - {at: 1.0, axis: 1, tracking: lost}
    - {at: 2.0, axis: 2, tracking: lost}
