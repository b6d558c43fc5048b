# path: task.domain @ 13
# sqrt(q2) on a domain that includes q2 < 0: J is NaN there
syncgen: 1
name: bad_task
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling: {mode: task}
task:
  h: ["q1", "sqrt(q2)"]
  domain: {q1: [-1, 1], q2: [-0.5, 1.3]}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
simulation:
  initial_position: [0.1, 0.5]
