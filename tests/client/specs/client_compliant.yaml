syncgen: 1
name: client_compliant
description: >
  Black-box client on a compliant plant: coupled error (11) with H4 and alpha 0.8, per-component gains, torque
  limited; the client's plant (and the simulation's) puts half of each axis's inertia behind a shaft of 200 N m/rad.
sample_time: 1.0e-4
axes:
  - {name: a1, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a2, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a3, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: a4, inertia: 1.0e-3, torque_limit: 2.0}
disturbance_observer: {gain: [1000, 1200, 1500, 2000]}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control:
  C: [50, 60, 70, 80]
  law: {type: linear, K: [20, 25, 15, 20]}
  observer_gain: 2000
simulation:
  duration: 4
  # the client's plant: true inertia x1.25 / x0.8, half of it behind the shaft (client.c load_share=0.5)
  plant: {inertia_scale: [1.25, 0.8, 1.25, 0.8], load_inertia: [6.25e-4, 4.0e-4, 6.25e-4, 4.0e-4],
          stiffness: 200, damping: 0.01}
  reference: {type: constant, value: [1.0, -1.5, 2.0, 3.0]}
