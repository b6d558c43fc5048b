# path: axes @ 7
# the axis definition reused with an anchor and alias
syncgen: 1
name: bad_yaml
sample_time: 1.0e-4
axes:
  - &motor {name: q1, inertia: 1.0e-3}
  - *motor
disturbance_observer: {gain: 2000}
coupling: {mode: tracking}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
