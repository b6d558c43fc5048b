# path: axes[0].torque_limit @ 7
# torque limit written as a signed bound
syncgen: 1
name: bad_limit
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: -2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling: {mode: tracking}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
