"""verify's saturation check can fail: a torque that sits on its limit (a loop limit-cycling on
encoder noise) is caught, where the peak |tau| of a saturated command never could be."""

import syncgen

SPEC = """syncgen: 1
name: gantry_lc
sample_time: 125e-6
axes:
  - {{name: left, inertia: {inertia}, torque_limit: 40}}
  - {{name: right, inertia: {inertia}, torque_limit: 40}}
disturbance_observer: {{gain: 1500}}
coupling: {{mode: coupled_error, matrix: hadamard, alpha: 0.8}}
control: {{C: [60, 60], law: {{type: linear, K: 20}}, observer_gain: 1500}}
sensors: {{counts_per_unit: 20861, estimator: {{type: difference, bandwidth: 3000}}}}
simulation:
  duration: 3
  reference: {{type: constant, value: [1, 1]}}
"""


def checks(inertia: float) -> dict:
    report = syncgen.verify(syncgen.loads_spec(SPEC.format(inertia=inertia)))
    return {c.name: c for c in report.checks}


def test_a_loop_limit_cycling_on_encoder_noise_fails_the_saturation_check():
    # a 17-bit encoder at 8 kHz, observer gains 1500 and a 1 kg m^2 axis: every stability check passes,
    # yet quantization noise through L sigma drives the torque between its limits
    c = checks(1.0)
    assert c["stability.spectral_radius.nominal"].passed
    for axis in ("left", "right"):
        sat = c[f"simulation.saturation.{axis}"]
        assert not sat.passed and sat.value > 0.5, sat
        assert sat.path.endswith("torque_limit")
    assert "simulation.torque_limit.left" not in c          # the check that could not fail is gone


def test_the_same_gains_on_a_light_axis_pass():
    c = checks(0.02)
    for axis in ("left", "right"):
        sat = c[f"simulation.saturation.{axis}"]
        assert sat.passed and sat.value <= 0.01, sat
