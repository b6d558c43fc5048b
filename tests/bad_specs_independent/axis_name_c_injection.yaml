# path: axes[1].name @ 8
# axis name carrying a C statement
syncgen: 1
name: bad_axes
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3}
  - {name: "q2[0]; } void pwn(void) { ", inertia: 1.0e-3}
disturbance_observer: {gain: 2000}
coupling: {mode: tracking}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
