syncgen: 1
name: dual_arm_sync
description: >
  Two 2-link planar arms in one vertical plane (bases 0.5 m apart, links 0.3 m and 0.25 m of 2 kg and
  1.5 kg) carrying one object: task-space synchronization (task_sync) of the end effectors,
  e_s = T e_h with T's rows the mean and the difference of the two arms' x and y errors; the
  differences (which would strain the object) get 4x the gains. The validation plant is the two
  arms' rigid-body dynamics with gravity.
sample_time: 1.0e-4
axes:
  - {name: a1, inertia: 0.24, torque_limit: 20}     # shoulders: M11(q0) = 0.234 kg m^2; gravity up to 9.2 N m
  - {name: a2, inertia: 0.03, torque_limit: 8}      # elbows: M22 = 0.031 kg m^2; gravity up to 1.8 N m
  - {name: b1, inertia: 0.24, torque_limit: 20}
  - {name: b2, inertia: 0.03, torque_limit: 8}
disturbance_observer: {gain: 2000}
coupling:
  mode: task_sync
  matrix: [[0.5, 0, 0.5, 0], [0, 0.5, 0, 0.5], [1, 0, -1, 0], [0, 1, 0, -1]]
task:
  h: ["l1*cos(a1) + l2*cos(a1 + a2)", "l1*sin(a1) + l2*sin(a1 + a2)",
      "base + l1*cos(b1) + l2*cos(b1 + b2)", "l1*sin(b1) + l2*sin(b1 + b2)"]
  constants: {l1: 0.3, l2: 0.25, base: 0.5}
  coordinates: [{name: xa, unit: m}, {name: ya, unit: m}, {name: xb, unit: m}, {name: yb, unit: m}]   # the two hands
  domain: {a1: [-0.5, 1.5], a2: [0.2, 2.8], b1: [0.5, 3.0], b2: [0.2, 2.8]}   # both elbows up
control:
  C: [30, 30, 120, 120]
  law: {type: linear, K: [20, 20, 80, 80]}       # K sets the slow pole: the differences get 4x too
  observer_gain: 2000
simulation:
  duration: 4
  initial_position: [0.6, 1.5, 1.6, 1.5]
  plant:
    viscous: 0.01
    coulomb: 0.05
    dynamics:                  # two identical arms of uniform rods, q from the horizontal, gravity along -y
      constants: {m1: 2.0, m2: 1.5, lc1: 0.15, lc2: 0.125, I1: 0.015, I2: 0.0078125, g: 9.81}   # I = m l^2 / 12
      mass_matrix:
        - ["I1 + I2 + m1*lc1^2 + m2*(l1^2 + lc2^2 + 2*l1*lc2*cos(a2))", "I2 + m2*(lc2^2 + l1*lc2*cos(a2))", 0, 0]
        - ["I2 + m2*(lc2^2 + l1*lc2*cos(a2))", "I2 + m2*lc2^2", 0, 0]
        - [0, 0, "I1 + I2 + m1*lc1^2 + m2*(l1^2 + lc2^2 + 2*l1*lc2*cos(b2))", "I2 + m2*(lc2^2 + l1*lc2*cos(b2))"]
        - [0, 0, "I2 + m2*(lc2^2 + l1*lc2*cos(b2))", "I2 + m2*lc2^2"]
      potential: "(m1*lc1 + m2*l1)*g*(sin(a1) + sin(b1)) + m2*lc2*g*(sin(a1 + a2) + sin(b1 + b2))"
  reference: {type: sine, amplitude: [0.04, 0.0, 0.04, 0.0], frequency: 0.25, offset: [0.25, 0.3, 0.25, 0.3]}
acceptance: {steady_state_error_max: 1.0e-4, sync_error_max: 1.0e-4}
