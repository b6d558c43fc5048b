# path: simulation.plant.inertia_scale @ 14
# true inertia 12 x 1e300 would be written as inf
syncgen: 1
name: gantry
sample_time: 1.0e-4
axes:
  - {name: left, inertia: 12.0, torque_limit: 800}
  - {name: right, inertia: 12.0, torque_limit: 800}
disturbance_observer: {gain: 800}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control: {C: [40, 40], law: {type: linear, K: 15}, observer_gain: 800}
simulation:
  duration: 2
  plant: {inertia_scale: 1.0e300}
