# path: task.domain @ 15
# 'unbounded' q1 written as +-1e39 with real: float (beyond FLT_MAX)
syncgen: 1
name: bad_task
sample_time: 1.0e-4
real: float
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling: {mode: task}
task:
  h: ["x0 + q1", "q2"]
  constants: {x0: 0.1}
  domain: {q1: [-1.0e39, 1.0e39], q2: [0.2, 2.8]}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
simulation:
  initial_position: [0.2, 1.4]
