# path: task.h[0] @ 12
# Python injected into h (must never reach eval)
syncgen: 1
name: bad_task
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2}
disturbance_observer: {gain: 2000}
coupling: {mode: task}
task:
  h: ["__import__('os').system('touch /tmp/syncgen_qa_pwned')", "q2"]
  domain: {q1: [-1, 1], q2: [-1, 1]}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
simulation:
  initial_position: [0.2, 1.4]
