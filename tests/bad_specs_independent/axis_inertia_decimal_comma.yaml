# path: axes[1].inertia @ 10
# European decimal comma
syncgen: 1
name: bad_inertia
sample_time: 1.0e-4
axes:
  - name: q1
    inertia: 1.0e-3
  - name: q2
    inertia: 1,5e-3
disturbance_observer: {gain: 2000}
coupling: {mode: tracking}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
