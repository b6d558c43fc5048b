# expect: name: 'fmi2Functions' would generate fmi2Functions.h, which shadows
syncgen: 1
name: fmi2Functions  # <- error
sample_time: 1.0e-4
axes:
  - {name: left, inertia: 12.0}
  - {name: right, inertia: 12.0}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control: {C: [40, 40], law: {type: linear, K: 15}, observer_gain: 800}
