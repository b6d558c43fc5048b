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


def test_the_white_noise_figure_is_the_stationary_variance_of_the_linear_loop_under_white_quantization_noise():
    # Monte Carlo on the same linearized loop: uniform noise of one count's width on each encoder
    d = design(syncgen.loads_spec(WHY.format(g=300)), emit_c=False)
    predicted = noise.white_ripple(d)
    A, B, C, D = noise.quantization_loop(d, resting=False)
    count = d.spec.sensors.count(0)
    rng = np.random.default_rng(3)
    z, taus = np.zeros(A.shape[0]), []
    for k in range(60000):
        n = rng.uniform(-count / 2, count / 2, 2)
        if k > 20000:
            taus.append(C[:2] @ z + D[:2] @ n)
        z = A @ z + B @ n
    measured = np.std(np.array(taus), axis=0)
    assert np.allclose(measured, predicted, rtol=0.1), (measured, predicted)


def test_an_unstable_loop_has_no_stationary_ripple():
    A = np.array([[1.01, 0.0], [0.0, 0.5]])
    assert noise.stationary_covariance(A, np.eye(2)) is None
    P = noise.stationary_covariance(np.array([[0.5]]), np.array([[1.0]]))
    assert P[0, 0] == pytest.approx(1 / (1 - 0.25))


def test_the_plant_is_sampled_exactly_with_its_friction_slope_and_springs():
    # the zero-order-hold model against a fine RK4 integration of the linearized plant over one sample
    from conftest import ROOT
    spec = syncgen.load_spec(ROOT / "specs" / "gantry2.yaml")
    p, n, ts = spec.simulation.plant, spec.n, spec.sample_time
    a = np.array([ax.inertia for ax in spec.axes]) * np.array(p.inertia_scale)
    b = np.array(p.viscous) + np.array(p.coulomb) / noise.COULOMB_WIDTH
    k = p.coupling_stiffness

    def f(x, tau):
        q, w = x[:n], x[n:]
        spring = k * np.array([q[0] - q[1], q[1] - q[0]])
        return np.concatenate([w, (tau - b * w - spring) / a])

    x0, tau = np.array([1e-3, -2e-3, 0.05, -0.02]), np.array([30.0, -10.0])
    x, h = x0.copy(), ts / 200
    for _ in range(200):
        k1 = f(x, tau); k2 = f(x + h / 2 * k1, tau); k3 = f(x + h / 2 * k2, tau); k4 = f(x + h * k3, tau)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    Ad, Bd = noise.plant_zoh(spec, resting=True)
    assert np.allclose(Ad @ x0 + Bd @ tau, x, rtol=1e-9, atol=1e-15)


def test_the_hunt_is_a_square_wave_whose_duty_is_where_the_rest_position_lies_between_two_counts():
    spec = syncgen.loads_spec(WHY.format(g=300))
    c = spec.sensors.count(0)
    assert np.allclose(noise.duty(spec, np.array([40 * c, 41.5 * c])), [0.0, 0.5])
    assert np.allclose(noise.duty(spec, np.array([40.25 * c, -3.75 * c])), [0.25, 0.25])
    assert np.allclose(noise.duty(spec, None), [0.5, 0.5])       # not known: the largest ripple
    d = design(spec, emit_c=False)
    assert np.allclose(noise.rest_position(d), [1.0, 1.0])      # joint space: the reference


def test_the_rest_position_of_a_task_mode_solves_h_of_q_equal_to_the_reference():
    from conftest import ROOT
    for path in sorted((ROOT / "specs").glob("*.yaml")):
        spec = syncgen.load_spec(path)
        if spec.task is None or spec.simulation.reference.type != "constant":
            continue
        d = design(spec, emit_c=False)
        q = noise.rest_position(d)
        assert q is not None, path.name
        assert np.allclose(np.array(d.h(q)).ravel(), spec.simulation.reference.value, atol=1e-9), path.name


def _rig_variants():
    import dataclasses
    from conftest import ROOT
    rig = syncgen.load_spec(ROOT / "specs" / "paper4_coupled_error.yaml")

    def estimator(kind, bw, dob):
        return dataclasses.replace(rig, dob_gain=dob, sensors=dataclasses.replace(
            rig.sensors, estimator=kind, bandwidth=(bw,) * 4))
    return {"observer": rig, "difference": estimator("difference", 2000.0, (2500.0,) * 4),
            "pll": estimator("pll", 2000.0, (2500.0,) * 4), "observer 100": estimator("observer", 100.0, ()),
            "why": syncgen.loads_spec(WHY.format(g=300)),
            "moving": syncgen.load_spec(ROOT / "specs" / "machine3.yaml")}


@pytest.mark.parametrize("case", ["observer", "difference", "pll", "observer 100", "why", "moving"])
def test_the_predicted_ripple_is_within_a_factor_2_of_the_simulated_rms(case):
    # at standstill (the rig and the new user's gantry, three estimators) the relay's describing function;
    # moving (machine3's sine) the white-noise figure: one prediction, chosen from the spec, not the run
    from syncgen.check.simulate import simulate
    spec = _rig_variants()[case]
    d = design(spec)
    predicted = noise.predicted_ripple(d)
    assert noise.at_rest(spec) == (case != "moving")
    rms = np.array(simulate(d).summary["tau_ripple_rms"])
    assert np.all(predicted > 0)
    assert np.all(np.abs(np.log(rms / predicted)) <= np.log(2.0)), (case, rms, predicted)


def test_a_reference_on_a_count_predicts_no_hunt_and_the_simulation_has_none():
    import dataclasses
    from syncgen.check.simulate import simulate
    rig = _rig_variants()["observer"]
    c = rig.sensors.count(0)
    on_counts = tuple(float(round(v / c) * c) for v in rig.simulation.reference.value)
    spec = dataclasses.replace(rig, simulation=dataclasses.replace(
        rig.simulation, reference=dataclasses.replace(rig.simulation.reference, value=on_counts)))
    d = design(spec)
    assert noise.hunts(d) == [] and np.all(noise.predicted_ripple(d) == 0)
    rms = np.array(simulate(d).summary["tau_ripple_rms"])
    moved = np.array(simulate(design(_rig_variants()["observer"])).summary["tau_ripple_rms"])
    assert np.all(rms < 0.01 * moved), (rms, moved)
