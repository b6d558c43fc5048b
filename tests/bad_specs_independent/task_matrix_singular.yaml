# path: task.matrix @ 12
# h = T_h q with a rank-1 T_h
syncgen: 1
name: bad_task
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling: {mode: task}
task:
  matrix: [[1, 2], [2, 4]]
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
