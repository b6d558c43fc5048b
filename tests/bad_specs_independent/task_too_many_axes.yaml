# path: axes @ 6
# task modes allow at most 6 axes
syncgen: 1
name: bad_task
sample_time: 1.0e-4
axes:
  - {name: a0, inertia: 1.0e-3}
  - {name: a1, inertia: 1.0e-3}
  - {name: a2, inertia: 1.0e-3}
  - {name: a3, inertia: 1.0e-3}
  - {name: a4, inertia: 1.0e-3}
  - {name: a5, inertia: 1.0e-3}
  - {name: a6, inertia: 1.0e-3}
  - {name: a7, inertia: 1.0e-3}
disturbance_observer: {gain: 2000}
coupling: {mode: task}
task:
  matrix: [[1, 0, 0, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0, 0, 0], [0, 0, 0, 1, 0, 0, 0, 0], [0, 0, 0, 0, 1, 0, 0, 0], [0, 0, 0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 0, 0, 1]]
control: {C: 60, law: {type: linear, K: 20}, observer_gain: 2000}
