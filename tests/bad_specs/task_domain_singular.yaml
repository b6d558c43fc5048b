# expect: task.domain: J(q) is singular in the domain
syncgen: 1
name: rig4
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3}
  - {name: q2, inertia: 1.0e-3}
disturbance_observer: {gain: 2500}
coupling: {mode: task}
task:
  h: ["l1*cos(q1) + l2*cos(q1 + q2)", "l1*sin(q1) + l2*sin(q1 + q2)"]
  constants: {l1: 0.3, l2: 0.25}
  domain: {q1: [-1.5, 1.5], q2: [-0.5, 2.8]}  # <- error
control:
  C: [250, 100]
  law: {type: linear, K: 6.5}
  observer_gain: 2500
simulation:
  duration: 1
  initial_position: [0.3, 1.2]
  reference: {type: constant, value: [0.3, 0.3]}
