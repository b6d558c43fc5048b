syncgen: 1
name: arm2_circle
description: >
  A 2-link planar arm (links 0.3 m and 0.25 m) whose end effector tracks a circle of radius
  0.05 m at 0.5 Hz: task mode on h(q) = end-effector position, J(q) by automatic differentiation.
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 2.0e-3, torque_limit: 5}      # shoulder
  - {name: q2, inertia: 1.0e-3, torque_limit: 5}      # elbow
disturbance_observer: {gain: 2000}
coupling: {mode: task}
task:
  h: ["l1*cos(q1) + l2*cos(q1 + q2)", "l1*sin(q1) + l2*sin(q1 + q2)"]
  constants: {l1: 0.3, l2: 0.25}
  coordinates: [{name: x, unit: m}, {name: y, unit: m}]      # the end effector
  domain: {q1: [-1.5, 1.5], q2: [0.2, 2.8]}     # elbow bent: J(q) regular (det J = l1 l2 sin q2)
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
simulation:
  duration: 4
  initial_position: [0.2, 1.4]
  plant: {inertia_scale: [1.2, 0.8], viscous: 1.0e-3, coulomb: 0.005, load: [0.02, -0.01]}
  reference: {type: sine, amplitude: [0.05, 0.05], frequency: 0.5, offset: [0.35, 0.25], phase: [1.5707963267948966, 0]}
acceptance: {steady_state_error_max: 1.0e-4}
