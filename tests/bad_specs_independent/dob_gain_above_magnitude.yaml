# path: disturbance_observer.gain @ 10
# gain 1e13 is beyond the 1e12 magnitude ceiling
syncgen: 1
name: bad_dob
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer:
  gain: 1.0e13
coupling: {mode: tracking}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
