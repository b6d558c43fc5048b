# path: task.domain @ 14
# exp(q1 / s) with s = 1 ms overflows to inf on the domain
syncgen: 1
name: bad_task
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling: {mode: task}
task:
  h: ["exp(q1 / s)", "q2"]
  constants: {s: 1.0e-3}
  domain: {q1: [-1, 1], q2: [0.2, 1.3]}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
simulation:
  initial_position: [0.1, 0.5]
