"""margins.py against loops whose margins are known independently: textbook discrete loops (closed form, or
the gain at which the closed loop's poles leave the unit circle), the one-axis PI-on-sigma loop derived by hand
from docs/derivation.md as a numpy state space, the closure check failing on a loop closed with the wrong sign,
and the loops `margins` lists for the example specs."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.signal
from conftest import ROOT

from syncgen.check import margins as M
from syncgen.check.certify import closed_loop_matrix
from syncgen.spec.loader import load, loads
from syncgen.synthesis.law import design

REL = 1e-3


def response(A, B, C, D, omega, ts):
    """C (zI - A)^-1 B + D at z = e^{j omega Ts}, SISO."""
    eye = np.eye(len(A))
    return np.array([(C @ np.linalg.solve(np.exp(1j * w * ts) * eye - A, B) + D)[0, 0]
                     for w in np.atleast_1d(omega)])


def bisect(f, lo, hi, iters=100):
    """A root of the real f between lo and hi (a sign change), by bisection."""
    flo = f(lo)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if (f(mid) > 0) == (flo > 0):
            lo, flo = mid, f(mid)
        else:
            hi = mid
    return 0.5 * (lo + hi)


def peak(f, grid):
    """max f over [grid[0], grid[-1]]: the grid's best point, refined by golden section on its neighbours."""
    vals = np.array([f(w) for w in grid])
    i = int(np.argmax(vals))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    r = (math.sqrt(5) - 1) / 2
    for _ in range(100):
        c, d = b - r * (b - a), a + r * (b - a)
        a, b = (a, d) if f(c) > f(d) else (c, b)
    return max(vals[i], f(0.5 * (a + b)))


def reference_margins(L, ts, low, points=20000):
    """The margins of the loop L(omega) from its exact response: crossings found on a log grid and bisected."""
    grid = np.logspace(math.log10(low), math.log10(math.pi / ts), points)
    grid[-1] = math.pi / ts
    resp = L(grid)
    mag = np.abs(resp) - 1.0
    wgc = [bisect(lambda w: abs(L(w)[0]) - 1.0, grid[i], grid[i + 1]) for i in np.nonzero(np.diff(np.sign(mag)))[0]]
    wpc = [bisect(lambda w: L(w)[0].imag, grid[i], grid[i + 1])
           for i in np.nonzero(np.diff(np.sign(resp.imag[:-1])))[0]]      # the Nyquist point: below
    wpc = [w for w in wpc if L(w)[0].real < 0] + ([grid[-1]] if resp[-1].real < 0 else [])
    factors = [1.0 / abs(L(w)[0]) for w in wpc]
    up, down = [f for f in factors if f > 1], [f for f in factors if f < 1]
    pms = [180.0 + math.degrees(np.angle(L(w)[0])) for w in wgc]
    alpha = 1.0 / peak(lambda w: abs(1.0 / (1.0 + L(w)[0]) - 0.5), grid)
    gamma = (1 + alpha / 2) / (1 - alpha / 2)
    return dict(gain_margin=20 * math.log10(min(up)) if up else math.inf,
                lower_gain_margin=-20 * math.log10(max(down)) if down else math.inf,
                phase_margin=min(pms) if pms else math.inf,
                delay_margin=min(math.radians(p) / w for p, w in zip(pms, wgc)) if pms else math.inf,
                gain_crossover=wgc[int(np.argmin([math.radians(p) / w for p, w in zip(pms, wgc)]))] if pms else None,
                sensitivity_peak=peak(lambda w: abs(1.0 / (1.0 + L(w)[0])), grid),
                disk_gain_margin=20 * math.log10(gamma),
                disk_phase_margin=math.degrees(math.acos(2.0 / (gamma + 1.0 / gamma))))


def assert_close(m, expected):
    for key, want in expected.items():
        got = getattr(m, key)
        assert got == pytest.approx(want, rel=REL), (key, got, want)


# ---------------------------------------------------------------- 1. textbook loops (margins.py's machinery)

def textbook(monkeypatch, A, B, C, D, ts):
    """loop_margins of the loop L = -(C (zI-A)^-1 B + D) sampled at ts, in place of a design's."""
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, D))
    monkeypatch.setattr(M, "broken_loop", lambda d, b, c, inertia_scale=None: (A, B, C, D))
    monkeypatch.setattr(M, "closed_loop_matrix", lambda d, inertia_scale=None: A + B @ C / (1.0 - D[0, 0]))
    fake = SimpleNamespace(spec=SimpleNamespace(sample_time=ts))
    return M.loop_margins(fake, "L", "textbook", np.ones(1), np.ones(1), "nominal")


def test_discrete_integrator(monkeypatch):
    """L(z) = k T/(z - 1): L(e^{jwT}) = kT e^{-jwT/2} / (2j sin(wT/2)), |L| = kT / (2 sin(wT/2)), phase
    -90 deg - wT/2: crossover wc = (2/T) asin(kT/2), PM = 90 deg - wc T/2; the phase is -180 only at Nyquist,
    where L = -kT/2: GM = 2/(kT); S = (z-1)/(z-1+kT) peaks there, Ms = 2/(2-kT)."""
    k, ts = 100.0, 1e-3
    m = textbook(monkeypatch, [[1.0]], [[1.0]], [[-k * ts]], [[0.0]], ts)
    wc = 2 / ts * math.asin(k * ts / 2)
    pm = 90.0 - math.degrees(wc * ts / 2)
    assert_close(m, dict(gain_crossover=wc, phase_margin=pm, delay_margin=math.radians(pm) / wc,
                         gain_margin=20 * math.log10(2 / (k * ts)), phase_crossover=math.pi / ts,
                         sensitivity_peak=2 / (2 - k * ts)))
    assert m.lower_gain_margin == math.inf
    assert m.closure_error == 0.0


def test_first_order_lag_with_delay(monkeypatch):
    """L(z) = k (1-p)/(z-p) z^-n (a sampled lag 1/(tau s + 1), n samples of delay). With theta = wT:
    |L| = 1 where |e^{j theta} - p| = k (1-p), cos theta_c = (1 + p^2 - k^2 (1-p)^2) / (2p); the phase is
    -n theta - arg(e^{j theta} - p), decreasing, -180 deg at one theta_pc (bisected on that exact phase)."""
    k, ts, tau, n = 5.0, 1e-3, 0.05, 5
    p = math.exp(-ts / tau)
    A = np.zeros((n + 1, n + 1))
    A[0, 0], A[0, n] = p, 1 - p                       # x' = p x + (1-p) s_n
    A[np.arange(2, n + 1), np.arange(1, n)] = 1.0     # s_{i+1}' = s_i
    B, C = np.eye(n + 1)[:, [1]], -k * np.eye(n + 1)[[0]]
    assert max(abs(np.linalg.eigvals(A + B @ C))) < 1
    theta_c = math.acos((1 + p * p - (k * (1 - p)) ** 2) / (2 * p))
    pm = 180.0 - math.degrees(n * theta_c + math.atan2(math.sin(theta_c), math.cos(theta_c) - p))
    theta_pc = bisect(lambda t: math.pi - n * t - math.atan2(math.sin(t), math.cos(t) - p), 1e-9, math.pi)
    gm = abs(complex(math.cos(theta_pc), math.sin(theta_pc)) - p) / (k * (1 - p))
    m = textbook(monkeypatch, A, B, C, [[0.0]], ts)
    assert_close(m, dict(gain_crossover=theta_c / ts, phase_margin=pm, delay_margin=math.radians(pm) * ts / theta_c,
                         gain_margin=20 * math.log10(gm), phase_crossover=theta_pc / ts))
    assert m.lower_gain_margin == math.inf


def stability_boundary(A, B, C, start, step):
    """The loop-gain factor where A + kappa B C first has a pole on the unit circle, from `start` (stable)
    multiplying by `step`, then bisected on the spectral radius."""
    rho = lambda kappa: max(abs(np.linalg.eigvals(A + kappa * B @ C))) - 1.0     # noqa: E731
    lo, hi = start, start * step
    while rho(hi) < 0:
        lo, hi = hi, hi * step
    return math.exp(bisect(lambda g: rho(math.exp(g)), math.log(lo), math.log(hi), 80))


def test_conditionally_stable_loop(monkeypatch):
    """L(s) = K (s+1)^2 / (s^3 (s/100 + 1)) sampled (ZOH): the phase is -270 deg at DC and rises above -180
    around the crossover: reducing the gain destabilizes too. Both gain margins are where the closed loop's
    poles leave the unit circle (eigenvalues, no frequency response); PM and Ms from the exact response."""
    K, ts = 10.0, 1e-3
    num, den = K * np.polymul([1, 1], [1, 1]), np.polymul([1, 0, 0, 0], [0.01, 1])
    A, B, C, D, _ = scipy.signal.cont2discrete(scipy.signal.tf2ss(num, den), ts, method="zoh")
    assert np.allclose(D, 0) and max(abs(np.linalg.eigvals(A - B @ C))) < 1
    m = textbook(monkeypatch, A, B, -C, D, ts)                 # y/u = -L
    up = stability_boundary(A, B, -C, 1.0, 1.5)
    down = stability_boundary(A, B, -C, 1.0, 1 / 1.5)
    ref = reference_margins(lambda w: response(A, B, C, D, w, ts), ts, 1e-3)
    assert_close(m, dict(gain_margin=20 * math.log10(up), lower_gain_margin=-20 * math.log10(down), **{
        k: ref[k] for k in ("phase_margin", "gain_crossover", "delay_margin", "sensitivity_peak")}))
    assert ref["gain_margin"] == pytest.approx(m.gain_margin, rel=REL)
    assert ref["lower_gain_margin"] == pytest.approx(m.lower_gain_margin, rel=REL)


# ---------------------------------------------------------------- 2. the one-axis PI-on-sigma loop, by hand

ONE_AXIS = """\
syncgen: 1
name: one_axis
sample_time: {ts}
axes:
  - {{name: q1, inertia: {a}}}
disturbance_observer: {{gain: {l}}}
coupling: {{mode: tracking}}
control:
  C: [{C}]
  law: {{type: linear, K: {K}}}
  observer_gain: {L}
simulation:
  duration: 0.1
  reference: {{type: constant, value: [1]}}
acceptance: {{settling_time_max: 1.0}}
"""


def hand_loop(a, ts, C, K, L, l):
    """The loop from the injected torque u to the step's torque y at rest (ref = dref = 0, started, en = 1),
    state (q, w, xi_d, xi_z), from docs/derivation.md:

        plant        q' = q + Ts w + Ts^2/(2a) u,     w' = w + Ts/a u     (the plant receives u alone)
        DOB          tauhat = xi_d - g a w,           xi_d' = xi_d + Ts g (y - xi_d + g a w)
        observer     sigma = C q + w,  fhat = xi_z - G sigma,  f = fhat - K sigma
                     xi_z' = xi_z + Ts G (f - xi_z + G sigma) = xi_z - Ts G K sigma   (fed f_z = (y - tauhat)/a)
        law          y = a f + tauhat = xi_d + a xi_z - a (G + K) C q - (a (G + K) + g a) w
    with g = (1 - e^{-l Ts})/Ts, G = (1 - e^{-L Ts})/Ts. In z, with p = e^{-l Ts}, P = e^{-L Ts}: tauhat =
    (1-p)/(z-p) (y - u) (a (w' - w) = Ts u), f = -[(1-P)/Ts + K (z-P)/(z-1)] sigma (a PI on sigma) and
    sigma = Ts/a [C Ts (z+1)/(2 (z-1)^2) + 1/(z-1)] u, so L = -y/u is `hand_transfer` below."""
    g, G = -math.expm1(-l * ts) / ts, -math.expm1(-L * ts) / ts
    A = np.array([[1, ts, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [-ts * G * K * C, -ts * G * K, 0, 1]], dtype=float)
    Cy = np.array([[-a * (G + K) * C, -a * (G + K) - g * a, 1.0, a]])
    A[2] += ts * g * (Cy[0] - [0, 0, 1, 0] + [0, g * a, 0, 0])
    B = np.array([[ts ** 2 / (2 * a)], [ts / a], [0.0], [0.0]])
    return A, B, Cy, np.zeros((1, 1))


def hand_transfer(a, ts, C, K, L, l, omega):
    """L(z) = (1-p)/(z-1) + a (z-p)/(z-1) [(1-P)/Ts + K (z-P)/(z-1)] Ts/a [C Ts (z+1)/(2(z-1)^2) + 1/(z-1)]."""
    z, p, P = np.exp(1j * np.asarray(omega) * ts), math.exp(-l * ts), math.exp(-L * ts)
    pi_sigma = (1 - P) / ts + K * (z - P) / (z - 1)
    sigma_per_u = ts / a * (C * ts * (z + 1) / (2 * (z - 1) ** 2) + 1 / (z - 1))
    return (1 - p) / (z - 1) + a * (z - p) / (z - 1) * pi_sigma * sigma_per_u


PAPER = dict(a=1e-3, ts=28.5e-6, C=250.0, K=6.5, L=2500.0, l=2500.0)
SLOW = dict(a=1e-3, ts=1e-3, C=20.0, K=20.0, L=200.0, l=200.0)


@pytest.mark.parametrize("p", [PAPER, SLOW], ids=["paper", "slow"])
def test_one_axis_loop_by_hand(p, figure):
    d = design(loads(ONE_AXIS.format(**p)), emit_c=False)
    A, B, C, D = hand_loop(**p)
    probe = np.array([0.3, 7.0, 150.0, 3e3, 0.99 * math.pi / p["ts"]])
    mine = response(A, B, C, D, probe, p["ts"])
    theirs = response(*M.broken_loop(d, np.ones(1), np.ones(1)), probe, p["ts"])
    np.testing.assert_allclose(-mine, hand_transfer(**p, omega=probe), rtol=1e-9)     # my two derivations
    np.testing.assert_allclose(mine, theirs, rtol=1e-9)                                # the same loop as syncgen's
    m = M.loop_margins(d, "q1", "the torque of q1", np.ones(1), np.ones(1), "nominal")
    ref = reference_margins(lambda w: -response(A, B, C, D, w, p["ts"]), p["ts"], 1e-3)
    assert np.isfinite([ref["gain_margin"], ref["lower_gain_margin"], ref["phase_margin"]]).all()
    assert_close(m, ref)
    up = stability_boundary(A, B, C, 1.0, 1.5)                 # the gain margins are the stability boundaries
    down = stability_boundary(A, B, C, 1.0, 1 / 1.5)
    assert m.gain_margin == pytest.approx(20 * math.log10(up), rel=REL)
    assert m.lower_gain_margin == pytest.approx(-20 * math.log10(down), rel=REL)
    assert m.closure_error <= M.CLOSURE_TOL
    figure(f"one-axis loop {p}: " + ", ".join(f"{k} {getattr(m, k):.6g} (rel {abs(getattr(m, k) / v - 1):.1e})"
                                               for k, v in ref.items()))


# ---------------------------------------------------------------- 3. the closure check can fail

@pytest.fixture(scope="module")
def tracking():
    return design(load(ROOT / "specs" / "paper4_tracking.yaml"), emit_c=False)


def test_closure_check_catches_the_wrong_sign(tracking):
    e1 = np.eye(tracking.spec.n)[0]
    A, B, C, D = M.broken_loop(tracking, e1, e1)
    assert D[0, 0] == 0
    certificate = closed_loop_matrix(tracking)
    assert M.closure_error(A + B @ C, certificate) < 1e-14
    assert M.closure_error(A - B @ C, certificate) >= 1e-6
    assert M.closure_error(A + 1.001 * B @ C, certificate) > M.CLOSURE_TOL    # a loop gain off by 0.1 %


# ---------------------------------------------------------------- 4. the loops of the example specs

def test_margins_of_the_tracking_spec(tracking):
    ms = M.margins(tracking)
    names = [ax.name for ax in tracking.spec.axes]
    assert [(m.plant, m.name) for m in ms] == [(plant, n) for plant in ("nominal", "simulated_inertia")
                                               for n in names]
    assert all(m.closure_error <= M.CLOSURE_TOL for m in ms)
    assert all(m.phase_margin > 0 and m.gain_margin > 0 and m.lower_gain_margin > 0 for m in ms)


def test_margins_of_the_sync_spec():
    d = design(load(ROOT / "specs" / "paper4_sync.yaml"), emit_c=False)
    ms = M.margins(d)
    names = [ax.name for ax in d.spec.axes] + [f"e_s[{i}]" for i in range(d.spec.n)]
    assert [(m.plant, m.name) for m in ms] == [(plant, n) for plant in ("nominal", "simulated_inertia")
                                               for n in names]
    assert all(m.closure_error <= M.CLOSURE_TOL for m in ms)
    for _, _, b, c in M.directions(d):
        assert c @ b == pytest.approx(1.0)


def test_the_batched_response_and_the_disk_margins_are_python_controls():
    """M.response and M.disk_margins replace python-control's per-frequency evaluation (30x
    slower on these loops): the same numbers."""
    import control
    d = design(load(ROOT / "specs" / "paper4_coupled_error.yaml"), emit_c=False)
    name, where, b, c = M.directions(d)[0]
    A, B, C, D = M.broken_loop(d, b, c)
    ts = d.spec.sample_time
    omega = np.logspace(0, np.log10(np.pi / ts) - 0.01, 300)
    L = -control.ss(A, B, C, D, dt=ts)
    ours = -M.response(A, B, C, D, np.exp(1j * omega * ts))
    theirs = np.asarray(L(np.exp(1j * omega * ts))).ravel()
    assert np.max(np.abs(ours - theirs) / np.abs(theirs)) < 1e-9
    _, dgm, dpm = control.disk_margins(L, omega)
    ours_gm, ours_pm = M.disk_margins(ours)
    assert ours_gm == pytest.approx(dgm, rel=1e-9) and ours_pm == pytest.approx(dpm, rel=1e-9)

