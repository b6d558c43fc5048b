syncgen: 1
name: gantry2_task
description: >
  The two-motor gantry controlled in task space: h = [common position, skew] = T_h q with
  T_h = [[0.5, 0.5], [1, -1]]; the skew loop is four times stiffer than the position loop.
sample_time: 1.0e-4
axes:
  - {name: left, motion: linear, inertia: 12.0, torque_limit: 800}     # kg, N
  - {name: right, motion: linear, inertia: 12.0, torque_limit: 800}
disturbance_observer: {gain: 800}
coupling: {mode: task}
task:
  matrix: [[0.5, 0.5], [1, -1]]
  coordinates: [{name: position, unit: m}, {name: skew, unit: m}]   # skew: left - right
control:
  C: [20, 80]                                    # position, skew
  law: {type: linear, K: 15}
  observer_gain: 800
simulation:
  duration: 4
  plant: {inertia_scale: [1.15, 0.9], viscous: 40, coulomb: 15, coupling_stiffness: 2.0e4,
          step_disturbance: {at: 2.0, torque: [150, 0]}}
  reference: {type: constant, value: [0.5, 0.0]}  # beam at 0.5 m, square
acceptance: {steady_state_error_max: 1.0e-5}
