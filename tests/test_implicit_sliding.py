"""The implicit sliding law (docs/derivation.md, "Implicit sliding mode"), on the CasADi step and the compiled rig.

The discrete closed loop, from the exact ZOH plant: sigma[k+1] = sigma + Ts C de_z + beta (f_z - r), beta =
Ts (1 + C Ts / 2). The implicit law is Psi = U sat(sigma / (phi + beta U)) with fhat = -Ts C de_z / beta + rhat:
without a disturbance sigma falls by exactly beta U per step, then is zero (to rounding) from the next step on.
"""

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

import syncgen
from syncgen.check.chatter import chatter_checks
from syncgen.check.verify import verify
from syncgen.emit.identity import canonical_json
from syncgen.spec import load
from syncgen.spec.model import ConvergenceLaw, ImplicitLaw, Law
from syncgen.synthesis.law import injection_gain
from syncgen.synthesis.psi import beta

from conftest import ROOT

IMPLICIT = ROOT / "specs" / "paper4_sliding_implicit.yaml"
EXPLICIT = ROOT / "specs" / "paper4_sliding.yaml"


def block(d, name):
    b = next(b for b in d.blocks if b.name == name)
    return slice(b.offset, b.offset + b.size)


def with_law(spec, law):
    return dataclasses.replace(spec, control=dataclasses.replace(spec.control, law=law))


def exact_run(d, ref, steps, load_torque=None):
    """The step driving the exact sampled double integrator of the nominal inertia (no friction, constant
    reference), from rest at q = 0: sigma = C G e + G de before each step, the torques and the velocities.
    `load_torque`: a constant per axis, or a function of the time at the sample's start (held over it)."""
    spec = d.spec
    n, ts = spec.n, spec.sample_time
    a = np.array([ax.inertia for ax in spec.axes])
    C = np.array(spec.control.C)
    const = np.zeros(n) if load_torque is None or callable(load_torque) else np.asarray(load_torque, dtype=float)
    x, started, en = np.zeros(d.n_states), np.zeros(d.n_states), np.ones(n)
    q, w = np.zeros(n), np.zeros(n)
    sigmas, taus, ws = [], [], []
    for k in range(steps):
        dist = load_torque(k * ts) if callable(load_torque) else const
        sigmas.append(C * (d.G @ (q - ref)) + d.G @ w)
        ws.append(w)
        tau, x = (np.array(v).ravel() for v in d.step(x, started, en, q, w, ref, np.zeros(n)))
        started[:] = 1
        taus.append(tau)
        acc = (tau - dist) / a
        q, w = q + ts * w + 0.5 * ts ** 2 * acc, w + ts * acc
    return np.array(sigmas), np.array(taus), np.array(ws)


def test_sigma_is_exactly_zero_after_a_finite_number_of_steps():
    """Rig (coupled error, the disturbance observer on), nominal plant, no disturbance: sigma falls by exactly
    beta U per step while outside the band, and from step ceil(|sigma0| / (beta U)) on it is zero to rounding."""
    spec = load(IMPLICIT)
    d = syncgen.design(spec, emit_c=False)
    ref = np.array([1.0, 2.0, 3.0, 4.0]) * 1e-3            # a short reaching phase (at most 40 steps)
    sig, _, _ = exact_run(d, ref, 400)
    b, U = beta(spec.control.C, spec.sample_time), np.array(spec.control.law.gain)
    s0 = np.abs(sig[0])
    reach = np.ceil(s0 / (b * U)).astype(int)               # the first step at which sigma is 0
    for i in range(spec.n):
        outside = sig[:reach[i] - 1, i]
        # the reaching phase: sigma[k+1] = sigma[k] - beta U sign(sigma[k]), exactly (to rounding)
        np.testing.assert_allclose(np.diff(sig[:reach[i], i]), -b[i] * U[i] * np.sign(outside),
                                   rtol=1e-9, atol=1e-12 * s0[i])
        assert abs(sig[reach[i] - 1, i]) <= b[i] * U[i] and abs(sig[reach[i] - 1, i]) > 1e-9 * s0[i]
        assert np.max(np.abs(sig[reach[i]:, i])) < 1e-12 * s0[i], i
    assert 0 < reach.max() < 50


def test_under_a_constant_load_sigma_and_the_torque_converge_to_the_equivalent_control():
    """A constant load: the disturbance observer's residual r decays at its pole, rhat follows, and
    sigma[k+1] = beta (rhat - r) goes to zero to rounding; the torque is then the equivalent control, the load
    plus what holds the axes on the surface, A G^-1 (-Ts C de_z / beta)."""
    spec = load(IMPLICIT)
    d = syncgen.design(spec, emit_c=False)
    ref = np.array([1.0, 2.0, 3.0, 4.0]) * 1e-3
    load_torque = np.array([0.01, -0.02, 0.015, 0.0])
    sig, taus, ws = exact_run(d, ref, 4000, load_torque)
    s0 = np.abs(sig[0])
    assert np.all(np.max(np.abs(sig[3000:]), axis=0) < 1e-12 * s0)
    ts, C = spec.sample_time, np.array(spec.control.C)
    a = np.array([ax.inertia for ax in spec.axes])
    surface = a * (d.G_inv @ (-ts * C / beta(C, ts) * (d.G @ ws[-1])))
    np.testing.assert_allclose(taus[-1], load_torque + surface, rtol=1e-9, atol=1e-12)


def _sine_load(t):
    """A smoothly changing load on every axis of the rig, N m."""
    return np.array([0.02, -0.015, 0.01, 0.025]) * np.sin(2 * np.pi * 20.0 * t + np.array([0.0, 1.0, 2.0, 3.0]))


def _band(spec, compensation, divisor, duration=0.06):
    """max |sigma| over the last third of `duration` under _sine_load, the rig at Ts / divisor."""
    law = spec.control.law
    s = with_law(spec, ImplicitLaw(law.type, law.gain, None, None, compensation=compensation))
    s = dataclasses.replace(s, sample_time=spec.sample_time / divisor)
    d = syncgen.design(s, emit_c=False)
    steps = int(round(duration / s.sample_time))
    sig, _, _ = exact_run(d, np.array([1.0, 2.0, 3.0, 4.0]) * 1e-3, steps, _sine_load)
    return np.max(np.abs(sig[2 * steps // 3:]), axis=0)


def test_one_sample_compensation_makes_the_band_order_ts_squared():
    """A load changing smoothly (20 Hz sines), the exact sampled plant: with `compensation: one_sample` rhat is
    last sample's residual, sigma[k+1] = beta (r[k-1] - r[k]) ~ Ts^2 r', so the band shrinks about 100x when Ts
    shrinks 10x; with the observer (fixed L) rhat lags r by r'/L and the band shrinks only about 10x."""
    spec = load(IMPLICIT)
    one = {div: _band(spec, "one_sample", div) for div in (1, 10)}
    obs = {div: _band(spec, "observer", div) for div in (1, 10)}
    np.testing.assert_array_less(70.0, one[1] / one[10])
    np.testing.assert_array_less(one[1] / one[10], 130.0)
    np.testing.assert_array_less(7.0, obs[1] / obs[10])
    np.testing.assert_array_less(obs[1] / obs[10], 13.0)
    np.testing.assert_array_less(one[1], obs[1])


def test_one_sample_compensation_is_refused_without_the_implicit_law():
    text = BAD.replace("discretization: implicit}", "compensation: one_sample}")
    with pytest.raises(syncgen.SpecError) as err:
        syncgen.loads_spec(text, source="bad.yaml")
    assert err.value.path == "control.law.compensation" and "discretization: implicit" in err.value.message
    bad = BAD.replace("discretization: implicit}", "discretization: implicit, compensation: one_step}")
    with pytest.raises(syncgen.SpecError) as err:
        syncgen.loads_spec(bad, source="bad.yaml")
    assert err.value.path == "control.law.compensation" and "must be one of" in err.value.message


def _explicit_step(spec, d, x, started, q, dq, ref, dref):
    """docs/derivation.md's explicit step in numpy (configuration modes, one loop): tau and x_next."""
    ts = spec.sample_time
    a = np.array([ax.inertia for ax in spec.axes])
    C, law = np.array(spec.control.C), spec.control.law
    g = np.array([injection_gain(v, ts) for v in spec.control.observer_gain])
    gd = np.array([injection_gain(v, ts) for v in spec.dob_gain])
    xd, xz = x[block(d, "dob")], x[block(d, "coupled")]
    sd, sz = started[block(d, "dob")], started[block(d, "coupled")]
    tauhat = np.where(sd > 0, xd - gd * a * dq, 0.0)
    sigma = C * (d.G @ (q - ref)) + d.G @ (dq - dref)
    fhat = np.where(sz > 0, xz - g * sigma, 0.0)
    U = np.array(law.gain)
    psi = U * (np.clip(sigma / np.array(law.boundary_layer), -1, 1) if law.boundary_layer else np.sign(sigma))
    f = fhat - psi
    limit = np.array([ax.torque_limit for ax in spec.axes])
    tau = np.clip(a * (d.G_inv @ f) + tauhat, -limit, limit)
    xi_d, xi_z = tauhat + gd * a * dq, fhat + g * sigma
    f_applied = d.G @ ((tau - tauhat) / a)
    return tau, np.concatenate([xi_d + ts * gd * (tau - xi_d + gd * a * dq),
                                xi_z + ts * g * (f_applied - xi_z + g * sigma)])


def _implicit_step(spec, d, x, started, q, dq, ref, dref):
    """The implicit step of docs/derivation.md in numpy: fhat = -Ts C de_z / beta + rhat, Psi = U sat(sigma /
    (phi + beta U)), xi' = xi + Ts g (f_applied - xi + h sigma) + h Ts C de_z, h = g Ts / beta."""
    ts = spec.sample_time
    a = np.array([ax.inertia for ax in spec.axes])
    C, law = np.array(spec.control.C), spec.control.law
    g = np.array([injection_gain(v, ts) for v in spec.control.observer_gain])
    gd = np.array([injection_gain(v, ts) for v in spec.dob_gain])
    b = beta(C, ts)
    h = g * ts / b
    xd, xz = x[block(d, "dob")], x[block(d, "coupled")]
    sd, sz = started[block(d, "dob")], started[block(d, "coupled")]
    tauhat = np.where(sd > 0, xd - gd * a * dq, 0.0)
    de_z = d.G @ (dq - dref)
    sigma = C * (d.G @ (q - ref)) + de_z
    rhat = np.where(sz > 0, xz - h * sigma, 0.0)
    U = np.array(law.gain)
    phi = np.array(law.boundary_layer) if law.boundary_layer else np.zeros(spec.n)
    f = -C * ts * de_z / b + rhat - U * np.clip(sigma / (phi + b * U), -1, 1)
    limit = np.array([ax.torque_limit for ax in spec.axes])
    tau = np.clip(a * (d.G_inv @ f) + tauhat, -limit, limit)
    xi_d, xi_z = tauhat + gd * a * dq, rhat + h * sigma
    f_applied = d.G @ ((tau - tauhat) / a)
    return tau, np.concatenate([xi_d + ts * gd * (tau - xi_d + gd * a * dq),
                                xi_z + ts * g * (f_applied - xi_z + h * sigma) + h * ts * C * de_z])


def _compare(spec, reference, draws=300):
    d = syncgen.design(spec, emit_c=False)
    rng = np.random.default_rng(7)
    n = spec.n
    for _ in range(draws):
        x = rng.normal(0, 10, d.n_states)
        started = rng.integers(0, 2, d.n_states).astype(float)
        # errors small enough to land inside the implicit band as often as outside it
        q, dq, ref, dref = (rng.normal(0, s, n) * rng.choice([1e-5, 1.0]) for s in (2.0, 5.0, 2.0, 5.0))
        tau, xn = (np.array(v).ravel() for v in d.step(x, started, np.ones(n), q, dq, ref, dref))
        want_tau, want_xn = reference(spec, d, x, started, q, dq, ref, dref)
        np.testing.assert_allclose(tau, want_tau, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(xn, want_xn, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("layer", [None, (50.0,) * 4])
def test_the_explicit_default_is_the_explicit_formula(layer):
    """paper4_sliding (no discretization key) and its sign-law variant: the step is docs/derivation.md's
    explicit law, the law is a plain ConvergenceLaw, and the build's meaning has no discretization key."""
    spec = load(EXPLICIT)
    assert type(spec.control.law) is ConvergenceLaw and spec.control.law.discretization == "explicit"
    assert "discretization" not in canonical_json(spec)
    _compare(with_law(spec, ConvergenceLaw(Law.SLIDING, spec.control.law.gain, None, layer)), _explicit_step)


@pytest.mark.parametrize("layer", [None, (50.0,) * 4])
def test_the_implicit_step_is_the_derived_law(layer):
    """paper4_sliding_implicit and its boundary-layer variant (Psi = U sat(sigma / (phi + beta U))),
    started and not: the step is the derivation's implicit law."""
    spec = load(IMPLICIT)
    assert isinstance(spec.control.law, ImplicitLaw) and spec.control.law.discretization == "implicit"
    assert '"discretization":"implicit"' in canonical_json(spec)
    law = spec.control.law
    _compare(with_law(spec, ImplicitLaw(law.type, law.gain, None, layer)), _implicit_step)


BAD = IMPLICIT.read_text()
LAW_LINE = next(i for i, line in enumerate(BAD.splitlines(), 1) if line.lstrip().startswith("law:"))


@pytest.mark.parametrize("edit, path, words", [
    (("law: {type: sliding, U: 2000, discretization: implicit}",
      "law: {type: finite_time, K: 200, rho: 0.5, discretization: implicit}"),
     "control.law.discretization", "implemented for the sliding law only"),
    (("discretization: implicit", "discretization: implict"), "control.law.discretization", "must be one of"),
    (("law: {type: sliding, U: 2000, discretization: implicit}",
      "law: {type: linear, K: 6.5, discretization: implicit}"),
     "control.law.discretization", "unknown key"),
])
def test_bad_discretization_is_refused_where_it_is_written(edit, path, words):
    text = BAD.replace(*edit)
    assert text != BAD
    with pytest.raises(syncgen.SpecError) as err:
        syncgen.loads_spec(text, source="bad.yaml")
    assert err.value.path == path and words in err.value.message, err.value
    assert err.value.line == LAW_LINE


def test_implicit_in_coupled_control_is_refused_with_exit_2(tmp_path):
    """Two loops sharing the torque: each one's one-step prediction would miss the other's part."""
    text = BAD.replace("coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}",
                       "coupling: {mode: coupled_control, matrix: hadamard, lambda: 0.8}")
    path = tmp_path / "cc.yaml"
    path.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "syncgen.cli", "build", str(path), "-o", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith(f"syncgen: error: {path}:{LAW_LINE}: control.law.discretization: "), proc.stderr
    assert "coupled_control" in proc.stderr and not (tmp_path / "out").exists()


def test_the_example_verifies():
    report = verify(load(IMPLICIT))
    assert report.passed, report.text()
    names = {c.name for c in report.checks}
    assert {"stability.spectral_radius.nominal", "equivalence.trajectory", "compile.strict_c99"} <= names


def test_on_the_rig_the_implicit_torque_does_not_chatter():
    """The rig's plant (inertia error, friction, springs), the same U, every sample recorded: at steady state
    the implicit law's mean |tau[k+1] - tau[k]| is at least 1000 x smaller than the explicit sign law's on every
    axis, and its steady-state error far smaller."""
    spec = load(IMPLICIT)
    spec = dataclasses.replace(spec, simulation=dataclasses.replace(spec.simulation, record_interval=spec.sample_time))
    sign = with_law(spec, ConvergenceLaw(Law.SLIDING, spec.control.law.gain, None, None))
    figures, errors = {}, {}
    for label, s in (("implicit", spec), ("explicit", sign)):
        d = syncgen.design(s)
        result = syncgen.simulate(s)
        checks = {c.name: c for c in chatter_checks(d, result)}
        assert all(c.threshold == "info" and c.passed for c in checks.values())
        figures[label] = np.array([checks[f"chatter.torque.{ax.name}"].value for ax in s.axes])
        errors[label] = max(a.steady_state_error for a in result.metrics.axes)
    assert np.all(figures["explicit"] > 0.1)                        # N m: switching at the sample rate
    assert np.all(figures["implicit"] * 1000 <= figures["explicit"])
    assert errors["implicit"] * 1000 <= errors["explicit"]


def test_no_chatter_checks_for_a_linear_law():
    spec = load(ROOT / "specs" / "paper4_coupled_error.yaml")
    assert chatter_checks(syncgen.design(spec, emit_c=False), None) == []
