"""Properties the derived law must have, checked on the CasADi step itself (not on printed formulas)."""

import math

import numpy as np
import pytest

import syncgen
from syncgen.synthesis.law import injection_gain, singular_scales
from syncgen.spec import named_matrix

BASE = """
syncgen: 1
name: t
sample_time: 1.0e-4
axes: [{{name: a, inertia: 2.0e-3}}, {{name: b, inertia: 1.0e-3}}]
{dob}
coupling: {coupling}
control: {{C: [30, 20], law: {{type: linear, K: 5}}, observer_gain: 800}}
"""


def make(coupling="{mode: tracking}", dob="disturbance_observer: {gain: 1000}"):
    return syncgen.design(syncgen.loads_spec(BASE.format(coupling=coupling, dob=dob)))


def block(d, name):
    b = next(b for b in d.blocks if b.name == name)
    return slice(b.offset, b.offset + b.size)


def test_disturbance_observer_estimate_converges_to_the_true_disturbance():
    """Open loop (feedback disabled, so tau = tauhat), exact sampled double integrator a q'' = tau - d:
    the estimate must converge to d, with the discrete pole exp(-l Ts) on every step."""
    d = make()
    a = np.array([2.0e-3, 1.0e-3])
    dist = np.array([0.3, -0.1])
    ts, l = 1.0e-4, 1000.0
    x = np.zeros(d.n_states)
    started = np.zeros(d.n_states)
    en = np.zeros(2)
    q, w = np.zeros(2), np.zeros(2)
    errors = []
    for _ in range(400):
        tau, x = (np.array(v).ravel() for v in d.step(x, started, en, q, w, np.zeros(2), np.zeros(2)))
        started[:] = 1
        # exact ZOH integration of the double integrator
        acc = (tau - dist) / a
        q, w = q + ts * w + 0.5 * ts ** 2 * acc, w + ts * acc
        tauhat = x[block(d, "dob")] - injection_gain(l, ts) * a * w   # the estimate the next step will use
        errors.append(tauhat - dist)
    errors = np.array(errors)
    assert np.all(np.abs(errors[-1]) < 1e-12 + 1e-9 * np.abs(dist))
    ratio = errors[1:50] / errors[:49]
    assert np.allclose(ratio, math.exp(-l * ts), rtol=1e-6)


def test_equivalent_control_observer_estimate_converges_to_the_equivalent_control():
    """No DOB, feedback disabled (f applied = 0), the plant coasting at constant velocity w0:
    sigma' = C G w0 = f - f_eq, so f_eq = -C G w0; the estimate must converge to it."""
    for coupling in ("{mode: tracking}", "{mode: sync, matrix: hadamard}",
                     "{mode: coupled_error, matrix: hadamard, alpha: 0.6}"):
        d = make(coupling, dob="")
        ts, L = 1.0e-4, 800.0
        g = injection_gain(L, ts)
        w0 = np.array([0.4, -0.7])
        f_eq = -np.diag([30.0, 20.0]) @ d.G @ w0
        x, started, en = np.zeros(d.n_states), np.zeros(d.n_states), np.zeros(2)
        q = np.array([0.1, 0.2])
        ref = np.array([0.0, 0.05])
        for _ in range(300):
            tau, x_next = (np.array(v).ravel() for v in d.step(x, started, en, q, w0, ref, np.zeros(2)))
            assert np.all(tau == 0)
            x, started = x_next, np.ones(d.n_states)
            q = q + ts * w0
        sigma = np.diag([30.0, 20.0]) @ d.G @ (q - ref) + d.G @ w0
        fhat = x - g * sigma
        assert np.allclose(fhat, f_eq, rtol=1e-9, atol=1e-9), coupling


def test_bumpless_start_every_estimate_starts_at_zero():
    """With a large initial error the first torque is the law's -Psi(sigma) alone: no -L sigma spike."""
    d = make("{mode: coupled_error, matrix: hadamard, alpha: 0.8}")
    q, ref = np.array([0.0, 0.0]), np.array([1.0, 2.0])
    tau, _ = (np.array(v).ravel() for v in d.step(np.zeros(d.n_states), np.zeros(d.n_states), np.ones(2),
                                                   q, np.zeros(2), ref, np.zeros(2)))
    sigma = np.diag([30.0, 20.0]) @ d.G @ (q - ref)
    expected = np.diag([2.0e-3, 1.0e-3]) @ d.G_inv @ (-5.0 * sigma)
    assert np.allclose(tau, expected, rtol=1e-12)
    # and what a non-bumpless start (observer state zero, "started") would have given: -L sigma more
    tau_spike, _ = (np.array(v).ravel() for v in d.step(np.zeros(d.n_states), np.ones(d.n_states), np.ones(2),
                                                         q, np.zeros(2), ref, np.zeros(2)))
    assert np.max(np.abs(tau_spike)) > 50 * np.max(np.abs(tau))


@pytest.mark.parametrize("n", [1, 2, 3, 5, 7, 16, 33])
def test_sync_error_zero_implies_tracking_error_zero(n):
    """e_s = T e = 0 has only e = 0 as solution, for the named matrices and the coupled error too."""
    names = ["common_difference"] + (["hadamard"] if n & (n - 1) == 0 else [])
    for name in names:
        T = np.array(named_matrix(name, n))
        assert np.linalg.matrix_rank(T) == n
        S = np.diag(np.sign(np.diag(T)))
        Omega = np.eye(n) + 0.8 * S @ T
        for M in (T, Omega):
            _, sv, vt = np.linalg.svd(M)
            assert sv[-1] > 1e-6 * sv[0]
            # the least-norm solution of M e = 0 with a unit component is not a null vector
            e = vt[-1]
            assert np.linalg.norm(M @ e) >= sv[-1] * 0.999


def test_common_difference_rows():
    T = named_matrix("common_difference", 3)
    assert T == ((1, 1, 1), (1, -1, 0), (0, 1, -1))


def test_singular_alphas_are_where_omega_is_singular():
    T = np.array([[1.0, 2.0], [3.0, 1.0]])          # S T has the eigenvalue 1 - sqrt(6) < 0
    S = np.diag(np.sign(np.diag(T)))
    scales = singular_scales(np.ones(2), S @ T)
    assert len(scales) == 1
    alpha = float(scales[0])
    assert abs(alpha - 1.0 / (math.sqrt(6) - 1.0)) < 1e-9
    assert abs(np.linalg.det(np.eye(2) + alpha * S @ T)) < 1e-9
    with pytest.raises(syncgen.SpecError) as err:
        make(f"{{mode: coupled_error, matrix: [[1, 2], [3, 1]], alpha: {alpha!r}}}")
    assert err.value.path == "coupling.alpha"
    assert "singular" in err.value.message and f"{alpha:.6g}" in err.value.message


def test_singular_and_ill_conditioned_matrices_are_rejected():
    with pytest.raises(syncgen.SpecError, match="singular"):
        make("{mode: sync, matrix: [[1, 1], [1, 1]]}")
    with pytest.raises(syncgen.SpecError, match="condition number"):
        make("{mode: sync, matrix: [[1, 1], [1, 1.000000000001]]}")


def test_coupled_control_input_map_and_fault_tolerance_structure():
    """tau = A f_q + lambda A T^-1 f_s + tauhat: with every tracking output disabled the sync loop
    alone still drives every axis (T is regular), so an axis loss leaves the machine controlled."""
    d = make("{mode: coupled_control, matrix: hadamard, lambda: 0.8}", dob="")
    q, ref = np.array([0.0, 0.0]), np.array([1.0, -1.0])
    tau, _ = (np.array(v).ravel() for v in d.step(np.zeros(d.n_states), np.zeros(d.n_states), np.zeros(2),
                                                   q, np.zeros(2), ref, np.zeros(2)))
    T = np.array(named_matrix("hadamard", 2))
    sigma_s = np.diag([30.0, 20.0]) @ T @ (q - ref)
    expected = np.diag([2.0e-3, 1.0e-3]) @ (0.8 * np.linalg.inv(T) @ (-5.0 * sigma_s))
    assert np.allclose(tau, expected, rtol=1e-12)
    assert np.all(np.abs(tau) > 0)


def test_saturation_and_observers_fed_the_applied_torque():
    spec = syncgen.loads_spec(BASE.format(coupling="{mode: tracking}", dob="disturbance_observer: {gain: 1000}")
                              .replace("inertia: 2.0e-3}", "inertia: 2.0e-3, torque_limit: 0.01}"))
    d = syncgen.design(spec)
    x = np.zeros(d.n_states)
    tau, xn = (np.array(v).ravel() for v in d.step(x, np.ones(d.n_states), np.ones(2), np.zeros(2), np.zeros(2),
                                                    np.array([5.0, 0.0]), np.zeros(2)))
    assert tau[0] == pytest.approx(0.01)          # saturated: |tau| <= limit
    ts, g = 1.0e-4, injection_gain(1000.0, 1.0e-4)
    # the DOB state moved by the applied torque, not by the unsaturated command
    assert xn[0] == pytest.approx(ts * g * 0.01)
