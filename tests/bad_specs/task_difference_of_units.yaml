# expect: task.coordinates: row 2 of coupling.matrix is a difference of xa [m], xb [rad]
syncgen: 1
name: dual_arm_sync
description: >
  Two 2-link planar arms (bases 0.5 m apart) carrying one object: task-space synchronization
  (task_sync) of the end effectors, e_s = T e_h with T's rows the mean and the difference of the
  two arms' x and y errors; the differences (which would strain the object) get 4x the gains.
sample_time: 1.0e-4
axes:
  - {name: a1, inertia: 2.0e-3, torque_limit: 5}
  - {name: a2, inertia: 1.0e-3, torque_limit: 5}
  - {name: b1, inertia: 2.0e-3, torque_limit: 5}
  - {name: b2, inertia: 1.0e-3, torque_limit: 5}
disturbance_observer: {gain: 2000}
coupling:
  mode: task_sync
  matrix: [[0.5, 0, 0.5, 0], [0, 0.5, 0, 0.5], [1, 0, -1, 0], [0, 1, 0, -1]]
task:
  h: ["l1*cos(a1) + l2*cos(a1 + a2)", "l1*sin(a1) + l2*sin(a1 + a2)",
      "base + l1*cos(b1) + l2*cos(b1 + b2)", "l1*sin(b1) + l2*sin(b1 + b2)"]
  constants: {l1: 0.3, l2: 0.25, base: 0.5}
  coordinates: [{name: xa, unit: m}, {name: ya, unit: m}, {name: xb, unit: rad}, {name: yb, unit: m}]  # <- error
  domain: {a1: [-0.5, 1.5], a2: [0.2, 2.8], b1: [0.5, 3.0], b2: [0.2, 2.8]}   # both elbows up
control:
  C: [30, 30, 120, 120]
  law: {type: linear, K: [20, 20, 80, 80]}       # K sets the slow pole: the differences get 4x too
  observer_gain: 2000
simulation:
  duration: 4
  initial_position: [0.6, 1.5, 1.6, 1.5]
  plant: {inertia_scale: [1.2, 0.8, 0.9, 1.3], viscous: 1.0e-3, coulomb: 0.005, load: [0.02, -0.01, 0.01, 0.03]}
  reference: {type: sine, amplitude: [0.04, 0.0, 0.04, 0.0], frequency: 0.25, offset: [0.25, 0.3, 0.25, 0.3]}
acceptance: {steady_state_error_max: 1.0e-4, sync_error_max: 1.0e-4}
