# expect: task.h[0]: must be at most 2000 characters, got 2102
syncgen: 1
name: rig4
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3}
  - {name: q2, inertia: 1.0e-3}
  - {name: q3, inertia: 1.0e-3}
  - {name: q4, inertia: 1.0e-3}
disturbance_observer: {gain: 2500}
coupling: {mode: task}
task:
  h: ["q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1 + q1", q2, q3, q4]  # <- error
  domain: {q1: [0, 1], q2: [0, 1], q3: [0, 1], q4: [0, 1]}
control:
  C: [250, 100, 250, 330]
  law: {type: linear, K: 6.5}
  observer_gain: 2500
simulation:
  duration: 1
  reference: {type: constant, value: [1, 2, 3, 4]}
acceptance: {settling_time_max: 1.5}
