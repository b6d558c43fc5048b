"""verify sees sensor noise: the quantization ripple of the torque is judged (and can fail), the failing
check names the gains that drive it, and the linear prediction of the ripple is what white quantization
noise gives through the linearized loop."""

import numpy as np
import pytest

import syncgen
from syncgen.check import noise
from syncgen.synthesis.law import design

# The new user's gantry of the issue: 8 kHz, a 17-bit encoder, a 1 kg m^2 axis, observer gains g.
WHY = """syncgen: 1
name: gantry_noise
sample_time: 125e-6
axes:
  - {{name: left, inertia: 1.0, torque_limit: 40}}
  - {{name: right, inertia: 1.0, torque_limit: 40}}
disturbance_observer: {{gain: {g}}}
coupling: {{mode: coupled_error, matrix: hadamard, alpha: 0.8}}
control: {{C: [60, 60], law: {{type: linear, K: 20}}, observer_gain: {g}}}
sensors: {{counts_per_rev: 131072, estimator: {{type: observer, bandwidth: 150}}}}
simulation:
  duration: 3
  reference: {{type: constant, value: [1, 1]}}
"""


def checks(g: float) -> dict:
    return {c.name: c for c in syncgen.verify(syncgen.loads_spec(WHY.format(g=g))).checks}


@pytest.fixture(scope="module")
def high_gain():
    return checks(1500)


def test_observer_gains_1500_fail_the_ripple_check_and_it_names_the_observer_gain(high_gain):
    c = high_gain
    assert c["stability.spectral_radius.nominal"].passed          # stable: noise, not stability, breaks it
    for axis in ("left", "right"):
        r = c[f"noise.torque_ripple.{axis}"]
        assert not r.passed and r.value > 4.0, r
        assert r.path == "acceptance.torque_ripple_max"
        assert "control.observer_gain drives it (lower it" in r.detail, r.detail


def test_the_same_design_with_gains_300_passes_it():
    c = checks(300)
    for axis in ("left", "right"):
        r = c[f"noise.torque_ripple.{axis}"]
        assert r.passed and r.value <= 4.0, r
        assert c[f"noise.velocity_error.{axis}"].passed


def test_the_old_torque_limit_check_that_could_not_fail_is_gone(high_gain):
    assert not any(name.startswith("simulation.torque_limit") for name in high_gain)


def test_the_prediction_is_the_stationary_variance_of_the_linear_loop_under_white_quantization_noise():
    # Monte Carlo on the same linearized loop: uniform noise of one count's width on each encoder
    d = design(syncgen.loads_spec(WHY.format(g=300)), emit_c=False)
    predicted = noise.predicted_ripple(d)
    A, B, C, D = noise.noise_loop(d, d.spec.simulation.plant.inertia_scale)
    count = d.spec.sensors.count(0)
    rng = np.random.default_rng(3)
    z, taus = np.zeros(A.shape[0]), []
    for k in range(60000):
        n = rng.uniform(-count / 2, count / 2, 2)
        if k > 20000:
            taus.append(C @ z + D @ n)
        z = A @ z + B @ n
    measured = np.std(np.array(taus), axis=0)
    assert np.allclose(measured, predicted, rtol=0.1), (measured, predicted)


def test_an_unstable_loop_has_no_stationary_ripple():
    A = np.array([[1.01, 0.0], [0.0, 0.5]])
    assert noise.stationary_covariance(A, np.eye(2)) is None
    P = noise.stationary_covariance(np.array([[0.5]]), np.array([[1.0]]))
    assert P[0, 0] == pytest.approx(1 / (1 - 0.25))


def test_the_simulated_ripple_lies_between_the_white_and_the_hunting_figures_and_near_one_of_them():
    # the rig on its encoder: the observer at rest hunts between two counts; a filtered difference with
    # Table 3's DOB makes wideband noise (the white-noise figure)
    from syncgen.check.simulate import simulate
    import dataclasses
    from conftest import ROOT
    rig = syncgen.load_spec(ROOT / "specs" / "paper4_coupled_error.yaml")
    difference = dataclasses.replace(rig, dob_gain=(2500.0,) * 4, sensors=dataclasses.replace(
        rig.sensors, estimator="difference", bandwidth=(2000.0,) * 4))
    for spec, regime in ((rig, "hunting"), (difference, "white")):
        d = design(spec)
        white, (hunting, _) = noise.predicted_ripple(d), noise.hunting_ripple(d)
        rms = np.array(simulate(d).summary["tau_ripple_rms"])
        assert np.all(white <= rms) and np.all(rms <= 1.5 * hunting), (white, rms, hunting)
        near = hunting if regime == "hunting" else white
        assert np.all(np.abs(np.log(rms / near)) <= np.log(2.0)), (regime, rms, near)
