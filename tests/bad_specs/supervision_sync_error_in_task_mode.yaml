# expect: supervision.sync_error: does not apply to mode 'task_sync'
# expect: the task coordinates need not share a unit; use following_error
syncgen: 1
name: arm2
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 2.0e-3, torque_limit: 5}
  - {name: q2, inertia: 1.0e-3, torque_limit: 5}
disturbance_observer: {gain: 2000}
coupling: {mode: task_sync, matrix: common_difference}
task:
  h: ["l1*cos(q1) + l2*cos(q1 + q2)", "l1*sin(q1) + l2*sin(q1 + q2)"]
  constants: {l1: 0.3, l2: 0.25}
  domain: {q1: [-1.5, 1.5], q2: [0.2, 2.8]}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
supervision:
  following_error: 0.001
  sync_error: 0.0005  # <- error
