# path: axes[1].inertia @ 9
# a U+2028 LINE SEPARATOR pasted into a quoted description: not a line break for editors, grep -n or YAML 1.2
syncgen: 1
name: bad_enc
description: "first line second line"
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3}
  - {name: q2, inertia: 0}
disturbance_observer: {gain: 2000}
coupling: {mode: tracking}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
