syncgen: 1
name: web_line32
description: >
  A web line of 32 driven rolls (printing, coating, textile finishing): each roll must track the
  line's motion and stay in step with its neighbours, or the web tears or slackens. Coupled error
  with the common-difference matrix (row k compares roll k with roll k+1). From 32 axes syncgen
  writes the step as loops over per-roll tables instead of straight-line code.
sample_time: 1.0e-4                          # 10 kHz drive loop
real: float                                  # the drives' Cortex-M4F
axes:
  - {name: r01, inertia: 2.0e-03, torque_limit: 3.0}
  - {name: r02, inertia: 2.0e-03, torque_limit: 3.0}
  - {name: r03, inertia: 2.5e-03, torque_limit: 3.0}
  - {name: r04, inertia: 2.5e-03, torque_limit: 3.0}
  - {name: r05, inertia: 3.0e-03, torque_limit: 3.0}
  - {name: r06, inertia: 3.0e-03, torque_limit: 3.0}
  - {name: r07, inertia: 2.5e-03, torque_limit: 3.0}
  - {name: r08, inertia: 2.5e-03, torque_limit: 3.0}
  - {name: r09, inertia: 2.0e-03, torque_limit: 3.0}
  - {name: r10, inertia: 2.0e-03, torque_limit: 3.0}
  - {name: r11, inertia: 2.5e-03, torque_limit: 3.0}
  - {name: r12, inertia: 2.5e-03, torque_limit: 3.0}
  - {name: r13, inertia: 3.0e-03, torque_limit: 3.0}
  - {name: r14, inertia: 3.0e-03, torque_limit: 3.0}
  - {name: r15, inertia: 2.5e-03, torque_limit: 3.0}
  - {name: r16, inertia: 2.5e-03, torque_limit: 3.0}
  - {name: r17, inertia: 2.0e-03, torque_limit: 3.0}
  - {name: r18, inertia: 2.0e-03, torque_limit: 3.0}
  - {name: r19, inertia: 2.5e-03, torque_limit: 3.0}
  - {name: r20, inertia: 2.5e-03, torque_limit: 3.0}
  - {name: r21, inertia: 3.0e-03, torque_limit: 3.0}
  - {name: r22, inertia: 3.0e-03, torque_limit: 3.0}
  - {name: r23, inertia: 2.5e-03, torque_limit: 3.0}
  - {name: r24, inertia: 2.5e-03, torque_limit: 3.0}
  - {name: r25, inertia: 2.0e-03, torque_limit: 3.0}
  - {name: r26, inertia: 2.0e-03, torque_limit: 3.0}
  - {name: r27, inertia: 2.5e-03, torque_limit: 3.0}
  - {name: r28, inertia: 2.5e-03, torque_limit: 3.0}
  - {name: r29, inertia: 3.0e-03, torque_limit: 3.0}
  - {name: r30, inertia: 3.0e-03, torque_limit: 3.0}
  - {name: r31, inertia: 2.5e-03, torque_limit: 3.0}
  - {name: r32, inertia: 2.5e-03, torque_limit: 3.0}
# 17-bit encoders on the roll motors (131072 counts/rev, direct drive), velocity estimated inside
sensors: {counts_per_rev: 131072, counter_bits: 32, estimator: {type: observer, bandwidth: 600}}
coupling: {mode: coupled_error, matrix: common_difference, alpha: 0.5}
control:
  C: 60
  law: {type: linear, K: 30}
  observer_gain: 1500
simulation:
  duration: 2
  plant: {inertia_scale: [1.3, 0.8, 1.1, 0.9, 1.2, 0.85, 1.0, 1.15, 0.9, 1.25, 0.8, 1.05, 1.1, 0.95, 1.2, 0.9, 1.3, 0.8, 1.1, 0.9, 1.2, 0.85, 1.0, 1.15, 0.9, 1.25, 0.8, 1.05, 1.1, 0.95, 1.2, 0.9], viscous: 1.0e-3, coulomb: 0.01,
          load: [0.05, 0.02, 0.08, 0.03, 0.06, 0.04, 0.07, 0.02, 0.05, 0.03, 0.08, 0.04, 0.06, 0.02, 0.07, 0.05, 0.05, 0.02, 0.08, 0.03, 0.06, 0.04, 0.07, 0.02, 0.05, 0.03, 0.08, 0.04, 0.06, 0.02, 0.07, 0.05]}
  reference: {type: sine, amplitude: 2, frequency: 0.5}
acceptance: {steady_state_error_max: 1.0e-4, sync_error_max: 1.0e-4, phase_margin_min: 35}
