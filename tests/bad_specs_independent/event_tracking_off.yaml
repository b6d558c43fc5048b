# path: simulation.events[0].tracking @ 19
# 'off' (a string in YAML 1.2) instead of lost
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
    - at: 1.0
      axis: 0
      tracking: off
