# path: task.domain @ 13
# XY table in polar task coordinates (angle, radius): J is undefined at the origin, which lies in the domain
syncgen: 1
name: bad_task
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling: {mode: task}
task:
  h: ["atan2(q2, q1)", "sqrt(q1^2 + q2^2)"]
  domain: {q1: [-1, 1], q2: [-1.3, 1]}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
simulation:
  initial_position: [0.5, 0.5]
