"""The `sensors` section: encoder counts in, position and velocity estimated inside.

Properties, not formulas: each estimator (the CasADi function `design(spec).estimator.function`) run open
loop on exactly quantized or exact trajectories converges without bias, has zero steady error along a
ramp, places its error dynamics' poles at exp(-bandwidth Ts), and the observer finds a constant
disturbance; the generated C unwraps 16- and 32-bit counters identically, equals the law fed the estimates,
refuses non-finite input without touching its state, homes, and keeps position exact over long travel in
float; the certificate includes the estimator's states.
"""

from __future__ import annotations

import ctypes
import math

import casadi as ca
import numpy as np
import pytest
from click.testing import CliRunner

import syncgen
from syncgen.check.certify import certify, state_labels
from syncgen.cli import main as cli_main
from syncgen.errors import SpecError
from syncgen.synthesis import design
from syncgen.synthesis.estimator import STATES_PER_AXIS

TS = 1e-4
COUNT = 2 * math.pi / 88064            # one count: 2048 counts/rev x gear 43, in rad
KINDS = ("difference", "pll", "observer")

SPEC = """syncgen: 1
name: {name}
sample_time: {ts}
real: {real}
axes:
  - {{name: a, inertia: {a0}}}
  - {{name: b, inertia: {a1}}}
{dob}coupling: {{mode: tracking}}
control: {{C: 50, law: {{type: linear, K: 20}}, observer_gain: 300}}
sensors: {{counts_per_rev: 2048, gear: 43, counter_bits: {bits}, direction: {direction},
          estimator: {{type: {kind}, bandwidth: {bw}}}}}
"""


def spec_text(kind: str, name: str = "sens", bw="[200, 300]", bits=32, direction=1, real="double",
              dob: bool = False, inertia=(0.01, 0.02), ts=TS) -> str:
    return SPEC.format(name=name, ts=ts, real=real, a0=inertia[0], a1=inertia[1], kind=kind, bw=bw, bits=bits,
                       direction=direction, dob="disturbance_observer: {gain: 400}\n" if dob else "")


def make_spec(kind: str, **kw):
    return syncgen.loads_spec(spec_text(kind, **kw))


# ---------------------------------------------------------------------------------------------------
# the estimator alone (CasADi), open loop
# ---------------------------------------------------------------------------------------------------

def run_estimator(est, y, dy, u=None):
    """Run `est` over the samples of y and dy (N x n; u: the torque applied over the sample ending at
    each sample, for the observer), from zero states: (q, dq, dist) estimates, each N x n."""
    N, n = y.shape
    m = STATES_PER_AXIS[est.kind]
    xc, ys, dys, us = ca.SX.sym("xc", n * m), ca.SX.sym("y", n), ca.SX.sym("dy", n), ca.SX.sym("u", n)
    q, dq, dist, xn = est.function(ca.vertcat(xc, us) if est.n_torque else xc, ys, dys)
    run = ca.Function("run", [xc, ys, dys, us], [xn, q, dq, dist]).mapaccum(N)
    u = np.zeros((N, n)) if u is None else u
    _, q, dq, dist = run(np.zeros(n * m), y.T, dy.T, u.T)
    return np.array(q).T, np.array(dq).T, np.array(dist).T


def quantized(q: np.ndarray, count: float = COUNT) -> tuple[np.ndarray, np.ndarray]:
    """y = one count x round(q / one count) and dy = y_k - y_(k-1) (0 at the first sample), as whole
    counts x one count: what the C computes from the counter."""
    r = np.round(q / count)
    return r * count, np.diff(r, axis=0, prepend=r[:1]) * count


def exact(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return q, np.diff(q, axis=0, prepend=q[:1])


def plant_trajectory(N: int, q0, w0, u, d, a) -> tuple[np.ndarray, np.ndarray]:
    """The sampled plant a q'' = u - d under the torque u held over each sample (exact integration):
    (q, w) at the N samples, with u[k] the torque over the sample from k to k + 1."""
    n = len(a)
    q, w = np.zeros((N, n)), np.zeros((N, n))
    q[0], w[0] = q0, w0
    for k in range(N - 1):
        acc = (u[k] - d) / a
        q[k + 1] = q[k] + TS * w[k] + 0.5 * TS * TS * acc
        w[k + 1] = w[k] + TS * acc
    return q, w


def applied(u: np.ndarray) -> np.ndarray:
    """The observer's torque input at sample k: the torque of the sample just ended, u[k-1] (0 at k = 0)."""
    return np.vstack([np.zeros((1, u.shape[1])), u[:-1]])


@pytest.fixture(scope="module")
def designs():
    return {kind: design(make_spec(kind), emit_c=False) for kind in KINDS}


N_OPEN = 10000                       # 1 s at Ts = 1e-4
WINDOW = slice(N_OPEN // 2, N_OPEN)  # the last half second
A = np.array([0.01, 0.02])


def constant_velocity(kind: str, v: float, load=(0.02, -0.03)):
    """(q, w, u, d) of both axes moving at constant velocity v: the observer's axes under a load d driven
    by the torque u = d (so the observer must find d to be unbiased); the others simply move."""
    d = np.array(load)
    u = np.tile(d, (N_OPEN, 1))
    q, w = plant_trajectory(N_OPEN, [0.3 * COUNT, -0.45 * COUNT], [v, v], u, d, A)
    assert np.allclose(w, v, rtol=1e-12)
    return q, w, u, d


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("v", [0.1, 1.0, -3.0])
def test_velocity_estimate_is_unbiased_at_constant_velocity_from_quantized_counts(designs, kind, v):
    # (a) 0.1 rad/s is 0.14 counts per sample (a count every 7 samples), 3 rad/s 4.2 counts per sample
    q, w, u, d = constant_velocity(kind, v)
    y, dy = quantized(q)
    _, dq, _ = run_estimator(designs[kind].estimator, y, dy, applied(u))
    duration = (WINDOW.stop - WINDOW.start) * TS
    bias = dq[WINDOW].mean(axis=0) - v
    # the mean of any estimate over the window is the distance it says was moved over the duration: it can
    # differ from the true mean only by the estimate's end-point errors, a fraction of a count
    assert np.all(np.abs(bias) < COUNT / duration), (kind, v, bias, COUNT / duration)
    assert np.all(np.abs(bias) < 0.01 * abs(v)), (kind, v, bias)
    rms = np.sqrt(((dq[WINDOW] - v) ** 2).mean(axis=0))
    backward = np.sqrt(((dy[WINDOW] / TS - v) ** 2).mean(axis=0))
    assert np.all(rms < backward), (kind, v, rms, backward)      # and it filters: below the plain difference


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("v", [1.0, -3.0])
def test_steady_error_along_a_ramp_is_zero_without_quantization(designs, kind, v):
    # (b) a constant velocity (for the observer under a load balanced by the torque), y exact
    q, w, u, d = constant_velocity(kind, v)
    qh, dq, _ = run_estimator(designs[kind].estimator, *exact(q), applied(u))
    assert np.all(np.abs(dq[-1] - v) < 1e-6 * abs(v)), (kind, dq[-1] - v)
    assert np.all(np.abs(dq[WINDOW] - v) < 1e-6 * abs(v)), kind
    assert np.all(np.abs(qh[-1] - q[-1]) < 1e-6 * COUNT), (kind, qh[-1] - q[-1])


def test_the_observer_tracks_an_accelerating_axis_exactly():
    # (b), the observer's model: a q'' = u - d with u = 0 under a load d (a constant deceleration through 0):
    # no steady error in position, velocity or disturbance either
    est = design(make_spec("observer"), emit_c=False).estimator
    d = np.array([0.02, -0.03])
    u = np.zeros((N_OPEN, 2))
    q, w = plant_trajectory(N_OPEN, [0.0, 0.0], [1.0, -1.0], u, d, A)
    assert np.sign(w[0, 0]) != np.sign(w[-1, 0]) and np.sign(w[0, 1]) != np.sign(w[-1, 1])
    qh, dq, dist = run_estimator(est, *exact(q), applied(u))
    assert np.all(np.abs(dq[-1] - w[-1]) < 1e-6 * np.abs(w[0])), dq[-1] - w[-1]
    assert np.all(np.abs(qh[-1] - q[-1]) < 1e-6 * COUNT), qh[-1] - q[-1]
    assert np.allclose(dist[-1], d, rtol=1e-6, atol=0), dist[-1]


@pytest.mark.parametrize("v", [0.0, 0.1, 1.0])
def test_the_observer_finds_a_constant_disturbance(v):
    # (d) a constant load d under the torque u = d: the disturbance estimate converges to d, exactly from exact
    # positions, and on average within 1% of it from quantized counts (also at rest: u = d holds the axis)
    est = design(make_spec("observer"), emit_c=False).estimator
    q, w, u, d = constant_velocity("observer", v)
    _, _, dist = run_estimator(est, *exact(q), applied(u))
    assert np.allclose(dist[-1], d, rtol=1e-6, atol=0), (v, dist[-1], d)
    _, _, dist = run_estimator(est, *quantized(q), applied(u))
    assert np.all(np.abs(dist[WINDOW].mean(axis=0) - d) < 0.01 * np.abs(d)), (v, dist[WINDOW].mean(axis=0), d)
    # a different load on the same motion: a different estimate (it is measured, not a constant of the design)
    _, _, dist2 = run_estimator(est, *exact(q), applied(u) + 0.01)
    assert np.allclose(dist2[-1], d + 0.01, rtol=1e-6), dist2[-1]


def error_dynamics(est, n: int) -> np.ndarray:
    """d xe_next / d xe over the estimator's own states (the observer's u_prev is an input, not a state):
    the estimator is affine in its states, so this is its estimation error's state matrix."""
    m = STATES_PER_AXIS[est.kind]
    xe = ca.SX.sym("xe", est.n_states)
    y, dy = ca.SX.sym("y", n), ca.SX.sym("dy", n)
    xn = est.function(xe, y, dy)[3]
    assert xn.shape[0] == n * m                   # xe_next excludes u_prev
    jac = ca.Function("J", [xe, y, dy], [ca.jacobian(xn, xe[:n * m])])
    J = np.array(jac(np.zeros(est.n_states), np.zeros(n), np.zeros(n)))
    J2 = np.array(jac(np.arange(est.n_states) * 0.1 + 1, [3.0, -2.0], [1e-3, -2e-3]))
    assert np.array_equal(J, J2) or np.allclose(J, J2, rtol=1e-14, atol=1e-15)    # affine: one matrix
    return J


def axis_block(J: np.ndarray, m: int, k: int) -> np.ndarray:
    return J[k * m:(k + 1) * m, k * m:(k + 1) * m]


def test_error_dynamics_poles_are_at_the_bandwidth(designs):
    # (c) per axis bandwidths 200 and 300 rad/s: each axis's poles at exp(-bw Ts), and the axes uncoupled
    bws = (200.0, 300.0)
    for kind, d in designs.items():
        m = STATES_PER_AXIS[kind]
        J = error_dynamics(d.estimator, 2)
        off = J.copy()
        for k in range(2):
            off[k * m:(k + 1) * m, k * m:(k + 1) * m] = 0
        assert np.all(off == 0), (kind, "the axes' estimators are coupled")
        for k, bw in enumerate(bws):
            z = math.exp(-bw * TS)
            eig = np.linalg.eigvals(axis_block(J, m, k))
            if kind == "difference":
                assert eig.size == 1 and abs(eig[0] - z) < 1e-12 * z, (kind, eig, z)
            elif kind == "pll":
                # kp = 2 bw, ki = bw^2 (critically damped in continuous time), discretized: both near exp(-bw Ts)
                assert eig.size == 2
                assert np.all(np.abs(np.abs(eig) - z) < 0.02 * z), (kind, eig, z)
            else:
                assert eig.size == 3
                assert np.all(np.abs(eig - z) < 1e-3 * z), (kind, eig, z)
                # a triple pole: the characteristic polynomial is (s - z)^3 (eigenvalues of a Jordan block
                # are ill-conditioned; its coefficients are not)
                assert np.allclose(np.poly(axis_block(J, m, k)), np.poly([z] * 3), rtol=0, atol=1e-9)


@pytest.mark.parametrize("bw, path", [("5000", "sensors.estimator.bandwidth"), ("6000", "sensors.estimator.bandwidth"),
                                      ("[200, 5000]", "sensors.estimator.bandwidth[1]")])
def test_the_pll_refuses_a_tracking_gain_at_or_beyond_the_sample_rate(bw, path):
    # Ts kp = Ts 2 bw >= 1: at Ts = 1e-4 the bandwidth must stay below 5000 rad/s
    with pytest.raises(SpecError) as exc:
        make_spec("pll", bw=bw)
    assert exc.value.path == path, exc.value
    assert exc.value.exit_code == 2
    make_spec("pll", bw="4900")                  # just below: accepted


def test_the_cli_exits_2_on_a_pll_bandwidth_beyond_the_sample_rate(tmp_path):
    f = tmp_path / "pll.yaml"
    f.write_text(spec_text("pll", bw="6000"))
    result = CliRunner().invoke(cli_main, ["build", str(f), "-o", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    assert "sensors.estimator.bandwidth" in result.output, result.output
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------------------------------
# the generated C (ctypes)
# ---------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def builds(tmp_path_factory):
    """name -> (spec, build folder): the specs the C tests share, each built once."""
    root = tmp_path_factory.mktemp("sensors")
    same = (0.01, 0.01)                  # identical axes: a direction -1 axis must give axis 0's torque
    texts = {
        "wrap16": spec_text("observer", name="wrap16", bw=200, bits=16, direction="[1, -1]", inertia=same),
        "wrap32": spec_text("observer", name="wrap32", bw=200, bits=32, direction="[1, -1]", inertia=same),
        "pll": spec_text("pll", name="cpll"),
        "difference": spec_text("difference", name="cdiff"),
        "observer_dob": spec_text("observer", name="cobsdob", dob=True),
        "float_pll": spec_text("pll", name="fpll", real="float"),
    }
    out = {}
    for key, text in texts.items():
        spec = syncgen.loads_spec(text)
        out[key] = (spec, syncgen.build(spec, root))
    return out


def raw(ctl) -> bytes:
    """The C state struct's bytes."""
    return ctypes.string_at(ctypes.addressof(ctl.state), ctypes.sizeof(ctl.state))


def same_state(s1: dict, s2: dict) -> bool:
    return s1.keys() == s2.keys() and all(np.asarray(s1[k]).tobytes() == np.asarray(s2[k]).tobytes() for k in s1)


def back_and_forth(steps: int, span: int) -> np.ndarray:
    """Whole counts moved: 0 -> span -> 0 along span (1 - cos) / 2, forward and back."""
    k = np.arange(steps + 1)
    return np.round(span * (1 - np.cos(2 * np.pi * k / steps)) / 2).astype(np.int64)


def test_counter_wrap_around_is_invisible_16_and_32_bits_both_directions(builds):
    # (e) 210 000 counts forward and back (> 3 x 65536: the 16-bit counter wraps 6 times), from next to the
    # wrap point: the 16-bit and 32-bit builds, and a 32-bit run far from any wrap, give the same torques bit
    # for bit at every step; axis 1 counts down (direction -1) along the same motion and gives axis 0's torque
    moved = back_and_forth(2000, 210_000)
    assert moved.max() > 3 * 65536 and np.abs(np.diff(moved)).max() < 32768
    pos = moved * COUNT
    ref = pos + 1e-3
    dref = np.gradient(pos, TS)
    runs = {"16 bits at the wrap": (builds["wrap16"][1], 16, (65536 - 37, 41)),
            "32 bits at the wrap": (builds["wrap32"][1], 32, ((1 << 32) - 37, 41)),
            "32 bits far from it": (builds["wrap32"][1], 32, (1_000_000_000, 3_000_000_000))}
    torques, finals = {}, {}
    for label, (folder, bits, start) in runs.items():
        ctl = syncgen.load(folder)
        mod = 1 << bits
        taus = []
        for k in range(moved.size):
            counts = [(start[0] + moved[k]) % mod, (start[1] - moved[k]) % mod]
            status, tau = ctl.step_counts(counts, [ref[k]] * 2, [dref[k]] * 2)
            assert status == 0, (label, k)
            taus.append(tau.copy())
        torques[label] = np.array(taus)
        st = ctl.get_state()
        finals[label] = st
        assert list(st["travel"]) == [0, 0], (label, st["travel"])
    labels = list(runs)
    t0 = torques[labels[0]]
    assert np.isfinite(t0).all() and np.abs(t0).max() > 0
    for label in labels[1:]:
        assert torques[label].tobytes() == t0.tobytes(), (label, np.abs(torques[label] - t0).max())
        for f in ("x", "position", "velocity"):
            assert finals[label][f].tobytes() == finals[labels[0]][f].tobytes(), (label, f)
    assert t0[:, 0].tobytes() == t0[:, 1].tobytes(), "direction -1: the same motion counted down differs"


def test_the_largest_move_between_two_steps_is_just_under_half_the_counter(builds):
    # the contract: a counter must move less than half its range between two accepted steps
    ctl = syncgen.load(builds["wrap16"][1])
    zero = [0.0, 0.0]
    start = [65000, 100]
    ctl.step_counts(start, zero, zero)
    ctl.step_counts([(start[0] + 32767) % 65536, (start[1] - 32767) % 65536], zero, zero)
    assert list(ctl.get_state()["travel"]) == [32767, 32767]
    ctl.step_counts(start, zero, zero)                                   # -32767
    assert list(ctl.get_state()["travel"]) == [0, 0]
    ctl.step_counts([(start[0] - 32768) % 65536, (start[1] + 32768) % 65536], zero, zero)
    assert list(ctl.get_state()["travel"]) == [-32768, -32768]         # half the range reads as backward


def closed_loop(ctl_counts, ctl_law, spec, steps: int = 400):
    """A closed loop of an Euler plant (a q'' = tau - load) on ctl_counts.step_counts, with the estimates
    of the CasADi estimator fed the same counts (and the torque applied) given to ctl_law.step: yields
    (k, tau from counts, tau from the law, the C's state, q_hat, dq_hat)."""
    d = design(spec, emit_c=False)
    est, n = d.estimator, spec.n
    count = np.array([spec.sensors.count(k) for k in range(n)])
    a_true = np.array([ax.inertia for ax in spec.axes]) * np.array([1.15, 0.9])
    load = np.array([0.05, -0.03])
    start = np.array([123_456_789, 4_000_000_000], dtype=np.int64)
    q, w = np.array([2e-3, -1e-3]), np.zeros(n)
    xe = np.zeros(est.n_states)
    prev = None
    for k in range(steps):
        t = k * TS
        ref = 0.02 * np.sin(2 * np.pi * 5 * t + np.array([0.0, 1.0]))
        dref = 0.02 * 2 * np.pi * 5 * np.cos(2 * np.pi * 5 * t + np.array([0.0, 1.0]))
        r = np.floor(q / count).astype(np.int64)         # the encoder's count
        status, tau_c = ctl_counts.step_counts(start + r, ref, dref)
        assert status == 0, k
        if prev is None:                                  # the first count is position 0 (home 0 after init)
            first = prev = r
        y = (r - first).astype(float) * count             # home + counts since homing x one count
        dy = (r - prev).astype(float) * count
        qh, dqh, _, xn = (np.array(v).ravel() for v in est.function(xe, y, dy))
        status, tau_l = ctl_law.step(qh, dqh, ref, dref)
        assert status == 0, k
        yield k, tau_c.copy(), tau_l.copy(), ctl_counts.get_state(), qh, dqh
        xe = np.concatenate([xn, tau_c]) if est.n_torque else xn
        prev = r
        acc = (tau_c - load) / a_true
        q = q + TS * w
        w = w + TS * acc


@pytest.mark.parametrize("key", ["pll", "difference", "observer_dob"])
def test_step_counts_is_the_law_fed_the_estimates(builds, key):
    # (f) with a disturbance_observer section the observer's estimates feed the law unchanged, as the pll's
    # and the difference's do: step_counts equals step on the CasADi estimator's q_hat, dq_hat
    spec, folder = builds[key]
    ctl_counts, ctl_law = syncgen.load(folder), syncgen.load(folder)
    d = design(spec, emit_c=False)
    assert not d.estimator.compensates and d.estimator.kind == key.split("_")[0]
    n_law = d.n_law_states
    moved_total = 0.0
    for k, tau_c, tau_l, st, qh, dqh in closed_loop(ctl_counts, ctl_law, spec):
        np.testing.assert_allclose(tau_c, tau_l, rtol=1e-9, atol=1e-12, err_msg=f"{key} step {k}")
        np.testing.assert_allclose(st["velocity"], dqh, rtol=1e-9, atol=1e-12, err_msg=f"{key} step {k}")
        np.testing.assert_allclose(st["position"], qh, rtol=1e-9, atol=1e-12, err_msg=f"{key} step {k}")
        np.testing.assert_allclose(st["x"][:n_law], ctl_law.get_state()["x"][:n_law], rtol=1e-9, atol=1e-12)
        moved_total = max(moved_total, float(np.abs(st["travel"]).max()))
    assert moved_total > 10, "the loop hardly moved: the test compares nothing"
    assert np.abs(tau_c).max() > 0


def test_step_counts_with_a_compensating_observer_is_the_design(builds):
    # (f) without a disturbance_observer section the observer's disturbance estimate is the law's tauhat,
    # which step (no estimator) does not have: the C's step_counts against the design's step_counts
    spec, folder = builds["wrap32"]
    d = design(spec, emit_c=False)
    assert d.estimator.compensates
    ctl = syncgen.load(folder)
    n, count = spec.n, spec.sensors.count(0)
    direction = np.array(spec.sensors.direction)
    start = np.array([(1 << 32) - 5, 7], dtype=np.int64)
    x, started = np.zeros(d.n_states), np.zeros(d.n_states)
    q, w, prev = np.array([1e-3, -2e-3]), np.zeros(n), None
    a = np.array([ax.inertia for ax in spec.axes])
    for k in range(300):
        ref = np.array([0.01, -0.01]) * min(1.0, k / 100)
        dref = np.zeros(n)
        r = np.floor(q / count).astype(np.int64)
        status, tau_c = ctl.step_counts(start + direction * r, ref, dref)
        assert status == 0
        if prev is None:
            first, prev = r, r
        y, dy = (r - first) * count, (r - prev) * count
        tau, x = (np.array(v).ravel() for v in d.step_counts(x, started, np.ones(n), y, dy, ref, dref))
        started[:d.n_law_states] = 1
        np.testing.assert_allclose(tau_c, tau, rtol=1e-9, atol=1e-12, err_msg=f"step {k}")
        np.testing.assert_allclose(ctl.get_state()["x"], x, rtol=1e-9, atol=1e-12, err_msg=f"step {k}")
        prev = r
        q, w = q + TS * w, w + TS * (tau_c - 0.02) / a
    assert np.abs(ctl.get_state()["travel"]).max() > 10


def test_the_compensating_observer_carries_the_load_in_closed_loop(builds):
    # without a disturbance_observer section the observer's estimate is the law's tauhat: under a constant load
    # it converges to the load (the sign the plant a q'' = u - d says), and the law's own equivalent-control
    # estimate is left with nearly nothing (it would carry 2 x load / a with the sign the wrong way round)
    spec, folder = builds["wrap32"]
    d = design(spec, emit_c=False)
    ctl = syncgen.load(folder)
    count, a = spec.sensors.count(0), np.array([ax.inertia for ax in spec.axes])
    direction = np.array(spec.sensors.direction)
    load = np.array([0.05, -0.03])
    q, w = np.array([3e-4, -2e-4]), np.zeros(2)
    m = STATES_PER_AXIS["observer"]
    dist, fhat, pos = [], [], []
    for k in range(10000):
        r = np.floor(q / count).astype(np.int64)
        status, tau = ctl.step_counts(direction * r, [0.0, 0.0], [0.0, 0.0])
        assert status == 0
        if k >= 5000:
            x = ctl.get_state()["x"]
            dist.append(x[d.n_law_states + m - 1::m][:2])
            fhat.append(x[:d.n_law_states])
            pos.append(r)
        w = w + TS * (tau - load) / a
        q = q + TS * w
    dist, fhat = np.array(dist).mean(axis=0), np.array(fhat).mean(axis=0)
    assert np.all(np.abs(dist - load) < 0.05 * np.abs(load)), (dist, load)
    assert np.all(np.abs(fhat) < 0.05 * np.abs(load) / a), (fhat, load / a)
    assert np.ptp(np.array(pos), axis=0).max() <= 2, "the axis does not hold its position under the load"


@pytest.mark.parametrize("bad", ["nan ref", "inf ref", "nan dref", "-inf dref"])
def test_non_finite_reference_is_refused_and_the_counter_value_not_taken(builds, bad):
    # (g) status NOT_FINITE, zero torque, the state byte for byte as it was, and the counter value of the
    # refused call not taken: the next call's difference counts from the last accepted value
    spec, folder = builds["wrap32"]
    ctl, twin = syncgen.load(folder), syncgen.load(folder)
    start = np.array([(1 << 32) - 20, 20], dtype=np.int64)
    direction = np.array(spec.sensors.direction)
    ref, dref = np.array([0.001, -0.001]), np.zeros(2)
    for k in range(50):                                  # moving: 3 counts a step
        counts = start + direction * 3 * k
        for c in (ctl, twin):
            assert c.step_counts(counts, ref, dref)[0] == 0
    before, before_raw = ctl.get_state(), raw(ctl)
    assert before["counting"] == 1 and np.abs(before["velocity"]).max() > 0
    bad_ref, bad_dref = ref.copy(), dref.copy()
    value = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}[bad.split()[0]]
    (bad_ref if bad.endswith(" ref") else bad_dref)[1 if "inf" in bad else 0] = value
    far = start + direction * (3 * 49 + 5000)            # a counter value 5000 counts on
    status, tau = ctl.step_counts(far, bad_ref, bad_dref)
    assert status == 1, bad
    assert tau.tobytes() == np.zeros(2).tobytes(), tau
    assert same_state(ctl.get_state(), before), bad
    assert raw(ctl) == before_raw, bad
    nxt = start + direction * (3 * 49 + 3)
    s1, t1 = ctl.step_counts(nxt, ref, dref)
    s2, t2 = twin.step_counts(nxt, ref, dref)
    assert s1 == s2 == 0
    assert list(ctl.get_state()["travel"] - before["travel"]) == [3, 3], "the refused call's counter value was taken"
    assert t1.tobytes() == t2.tobytes() and raw(ctl) == raw(twin)


@pytest.mark.parametrize("key", ["pll", "difference"])
def test_set_position_homes_an_axis(builds, key):
    # (h) the pll and the difference report the measured position as their position estimate
    spec, folder = builds[key]
    count = np.array([spec.sensors.count(k) for k in range(spec.n)])
    ctl, twin = syncgen.load(folder), syncgen.load(folder)
    zero = [0.0, 0.0]
    start = np.array([1000, (1 << 32) - 3], dtype=np.int64)
    ctl.set_position(0, 0.25)                           # before the first count: that count is 0.25
    for c in (ctl, twin):
        c.step_counts(start, zero, zero)
    assert ctl.get_state()["position"].tolist() == [0.25, 0.0]
    for k in range(1, 30):                              # 2 counts a step on axis 0, -1 on axis 1
        for c in (ctl, twin):
            c.step_counts(start + k * np.array([2, -1]), zero, zero)
    assert ctl.get_state()["position"].tolist() == [0.25 + 58 * count[0], -29 * count[1]]
    # homing mid-motion: the next estimate is q0 plus the counts moved since; the velocity estimate is kept
    ctl.set_position(1, -1.5)
    for c in (ctl, twin):
        c.step_counts(start + 30 * np.array([2, -1]), zero, zero)
    st = ctl.get_state()
    assert st["position"].tolist() == [0.25 + 60 * count[0], -1.5 + (-1) * count[1]]
    assert st["velocity"].tobytes() == twin.get_state()["velocity"].tobytes()
    assert np.abs(st["velocity"]).min() > 0
    # a NaN or infinite q, and an axis out of range, are ignored: the state byte for byte as it was
    before = raw(ctl)
    for axis, q in ((0, math.nan), (1, math.inf), (0, -math.inf), (-1, 0.5), (2, 0.5), (1000, 0.5)):
        ctl.set_position(axis, q)
        assert raw(ctl) == before, (axis, q)
    ctl.step_counts(start + 31 * np.array([2, -1]), zero, zero)
    assert ctl.get_state()["position"].tolist() == [0.25 + 62 * count[0], -1.5 + (-2) * count[1]]


def test_the_observer_homed_before_its_first_count_starts_there(builds):
    spec, folder = builds["wrap32"]
    ctl = syncgen.load(folder)
    ctl.set_position(0, 0.7)
    ctl.set_position(1, -0.2)
    ctl.step_counts([5, 9], [0.7, -0.2], [0.0, 0.0])
    assert ctl.get_state()["position"].tolist() == [0.7, -0.2]


def test_long_travel_in_float_comes_back_exactly(builds):
    # (i) real: float, 1e6 counts (71 rad) away and back: the position is home + a 64-bit count x one count,
    # so it is exactly home again at the end, and within float's rounding of |y| all along
    spec, folder = builds["float_pll"]
    ctl = syncgen.load(folder)
    count = np.float32(spec.sensors.count(0))
    home = np.float32(0.3)
    ctl.set_position(0, float(home))
    ctl.set_position(1, float(home))
    moved = back_and_forth(4000, 1_000_000)
    assert moved.max() == 1_000_000
    start = np.array([17, 5], dtype=np.int64)
    naive = np.float32(home)
    for k in range(moved.size):
        pos = float(home) + moved[k] * float(count)
        ctl.step_counts(start + moved[k], [pos] * 2, [0.0, 0.0])
        st = ctl.get_state()
        assert np.all(np.abs(st["position"] - pos) <= 2e-7 * abs(pos)), (k, st["position"], pos)
        if k:
            naive = np.float32(naive + np.float32(moved[k] - moved[k - 1]) * count)
    st = ctl.get_state()
    assert list(st["travel"]) == [0, 0]
    assert st["position"].tobytes() == np.array([home, home], dtype=np.float32).tobytes(), st["position"]
    # what the count avoids: summing the steps in float does drift
    assert naive != home, "float accumulation happened not to drift: the test shows nothing"


# ---------------------------------------------------------------------------------------------------
# the certificate
# ---------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", KINDS)
def test_the_certificate_includes_the_estimator(designs, kind):
    d = designs[kind]
    n = d.spec.n
    cert = certify(d)
    assert cert.n_states == 3 * n + d.n_states              # plant q, w, last position, the controller's x
    assert d.n_states > d.n_law_states                      # which includes the estimator's states
    labels = state_labels(d)
    assert len(labels) == cert.n_states
    assert labels.count("estimator.estimator") == n * STATES_PER_AXIS[kind]
    assert labels.count("sensor.last_position") == n
    assert cert.stable, cert.spectral_radius
    if kind == "observer":
        assert any("estimator.estimator" in m.states for m in cert.modes), [m.states for m in cert.modes]
        # the observer is fed the applied torque and the nominal plant: its error's poles are the loop's
        for bw in (200.0, 300.0):
            z = math.exp(-bw * TS)
            near = [m for m in cert.modes if abs(m.z - z) < 1e-3 * z]
            assert len(near) == 3, (bw, [m.z for m in cert.modes])
            assert any("estimator.estimator" in m.states for m in near), [m.states for m in near]
