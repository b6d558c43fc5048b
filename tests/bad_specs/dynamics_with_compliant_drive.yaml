# expect: simulation.plant.dynamics: not with compliant drives
syncgen: 1
name: arm2_circle
description: >
  A 2-link planar arm in a vertical plane (links 0.3 m and 0.25 m of 2 kg and 1.5 kg) whose end
  effector tracks a circle of radius 0.05 m at 0.5 Hz: task mode on h(q) = end-effector position,
  J(q) by automatic differentiation; the validation plant is the arm's rigid-body dynamics with gravity.
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 0.25, torque_limit: 20}     # shoulder: M11(q0) = 0.245 kg m^2; gravity up to 9.2 N m
  - {name: q2, inertia: 0.03, torque_limit: 8}      # elbow: M22 = 0.031 kg m^2; gravity up to 1.8 N m
disturbance_observer: {gain: 2000}
coupling: {mode: task}
task:
  h: ["l1*cos(q1) + l2*cos(q1 + q2)", "l1*sin(q1) + l2*sin(q1 + q2)"]
  constants: {l1: 0.3, l2: 0.25}
  coordinates: [{name: x, unit: m}, {name: y, unit: m}]      # the end effector; y is up
  domain: {q1: [-1.5, 1.5], q2: [0.2, 2.8]}     # elbow bent: J(q) regular (det J = l1 l2 sin q2)
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
simulation:
  duration: 4
  initial_position: [0.2, 1.4]
  plant:
    viscous: 0.01
    load_inertia: [0.1, 0.01]
    stiffness: [1.0e4, 1.0e3]
    coulomb: 0.05
    dynamics:                  # uniform rods, centre of mass at mid-link; q1 from the horizontal, gravity along -y   # <- error
      constants: {m1: 2.0, m2: 1.5, lc1: 0.15, lc2: 0.125, I1: 0.015, I2: 0.0078125, g: 9.81}   # I = m l^2 / 12
      mass_matrix:
        - ["I1 + I2 + m1*lc1^2 + m2*(l1^2 + lc2^2 + 2*l1*lc2*cos(q2))", "I2 + m2*(lc2^2 + l1*lc2*cos(q2))"]
        - ["I2 + m2*(lc2^2 + l1*lc2*cos(q2))", "I2 + m2*lc2^2"]
      potential: "(m1*lc1 + m2*l1)*g*sin(q1) + m2*lc2*g*sin(q1 + q2)"
  reference: {type: sine, amplitude: [0.05, 0.05], frequency: 0.5, offset: [0.35, 0.25], phase: [1.5707963267948966, 0]}
acceptance: {steady_state_error_max: 1.0e-4}
