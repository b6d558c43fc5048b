# path: task.domain @ 13
# det J = 3 q2^2 vanishes at q2 = 0 inside the domain without changing sign
syncgen: 1
name: bad_task
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling: {mode: task}
task:
  h: ["q1", "q2^3"]
  domain: {q1: [-1, 1], q2: [-0.7, 1.3137]}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
simulation:
  initial_position: [0.1, 0.5]
