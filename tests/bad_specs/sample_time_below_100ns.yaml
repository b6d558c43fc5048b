# expect: sample_time: must be >= 1e-07 s (a 10 MHz loop
syncgen: 1
name: rig4
sample_time: 2.0e-10  # <- error
axes:
  - {name: q1, inertia: 1.0e-3}
  - {name: q2, inertia: 1.0e-3}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control: {C: [250, 100], law: {type: linear, K: 6.5}, observer_gain: 2500}
