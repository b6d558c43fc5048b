# expect: YAML anchors and aliases are not allowed
syncgen: 1
name: rig4
sample_time: 1.0e-4
description:
  lol0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]  # <- error
  lol1: &a1 [*a0, *a0, *a0, *a0, *a0, *a0, *a0, *a0, *a0]
  lol2: &a2 [*a1, *a1, *a1, *a1, *a1, *a1, *a1, *a1, *a1]
  lol3: &a3 [*a2, *a2, *a2, *a2, *a2, *a2, *a2, *a2, *a2]
  lol4: &a4 [*a3, *a3, *a3, *a3, *a3, *a3, *a3, *a3, *a3]
  lol5: &a5 [*a4, *a4, *a4, *a4, *a4, *a4, *a4, *a4, *a4]
  lol6: &a6 [*a5, *a5, *a5, *a5, *a5, *a5, *a5, *a5, *a5]
  lol7: &a7 [*a6, *a6, *a6, *a6, *a6, *a6, *a6, *a6, *a6]
  lol8: &a8 [*a7, *a7, *a7, *a7, *a7, *a7, *a7, *a7, *a7]
axes:
  - {name: q1, inertia: 1.0e-3}
  - {name: q2, inertia: 1.0e-3}
  - {name: q3, inertia: 1.0e-3}
  - {name: q4, inertia: 1.0e-3}
disturbance_observer: {gain: 2500}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control:
  C: [250, 100, 250, 330]
  law: {type: linear, K: 6.5}
  observer_gain: 2500
simulation:
  duration: 1
  reference: {type: constant, value: [1, 2, 3, 4]}
acceptance: {settling_time_max: 1.5}
