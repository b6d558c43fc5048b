# expect: task.domain.q2: is required: the domain must bound every axis where J(q) is to be regular; missing: q2
syncgen: 1
name: rig4
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3}
  - {name: q2, inertia: 1.0e-3}
disturbance_observer: {gain: 2500}
coupling: {mode: task_coupled_error, matrix: hadamard, alpha: 0.8}
task:
  h: ["cos(q1) + cos(q1 + q2)", "sin(q1) + sin(q1 + q2)"]
  domain: {q1: [-1, 1]}  # <- error
control:
  C: [250, 100]
  law: {type: linear, K: 6.5}
  observer_gain: 2500
simulation:
  duration: 1
  initial_position: [0.3, 1.2]
  reference: {type: constant, value: [0.3, 0.3]}
