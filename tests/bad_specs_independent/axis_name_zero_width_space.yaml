# path: axes[0].name @ 7
# an invisible zero-width space (U+200B) after the name
syncgen: 1
name: bad_axes
sample_time: 1.0e-4
axes:
  - {name: q1​, inertia: 1.0e-3}
  - {name: q2, inertia: 1.0e-3}
disturbance_observer: {gain: 2000}
coupling: {mode: tracking}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
