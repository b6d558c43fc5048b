"""Compliant (two-mass) drives in the validation plant (simulation.plant.load_inertia, stiffness, damping, encoder).

The properties: the plant the analysis samples has the two-mass drive's resonance and anti-resonance (eigenvalues
and transmission zeros of the continuous model, poles of the sampled one), and its sampling is the exact
zero-order hold; the generated simulation's free response oscillates at the resonance, also where it substeps;
the measured side is what the CSV's q columns hold; a very stiff shaft gives the rigid plant's results; verify
fails a spec whose low, lightly damped resonance destabilizes the loop and passes the stiff one; every bad value
is a located error.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.integrate
import scipy.optimize

import syncgen
from syncgen.check import certify, margins, twomass
from syncgen.check.simulate import simulate
from syncgen.errors import SpecError

ROOT = Path(__file__).resolve().parent.parent
GEARED = ROOT / "specs" / "paper4_geared.yaml"

# two axes, q1 a two-mass drive (true inertia 1.2e-3: 5e-4 behind the shaft), q2 rigid
BASE = """\
syncgen: 1
name: two_mass
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3}
  - {name: q2, inertia: 1.0e-3}
disturbance_observer: {gain: 2500}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control: {C: 50, law: {type: linear, K: 10}, observer_gain: 1000}
simulation:
  duration: 0.5
  record_interval: 1.0e-4
  plant: {inertia_scale: [1.2, 1.0], load_inertia: [5.0e-4, 0], stiffness: STIFF, damping: DAMP, encoder: ENC}
  reference: {type: constant, value: [0.1, 0.2]}
"""


def spec_of(stiffness=100.0, damping=0.0, encoder="motor", base=BASE, **replace):
    text = base
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new)
    text = text.replace("STIFF", repr(stiffness)).replace("DAMP", repr(damping)).replace("ENC", encoder)
    return syncgen.spec.loads(text, "two_mass.yaml")


J, JL = 1.2e-3, 5.0e-4
JM = J - JL


def closed_form(k):
    return math.sqrt(k * (JM + JL) / (JM * JL)), math.sqrt(k / JL)


def test_resonance_and_anti_resonance_of_the_continuous_plant():
    k = 100.0
    spec = spec_of(k)
    (r,) = twomass.resonances(spec)
    w_r, w_a = closed_form(k)
    assert r.omega_r == pytest.approx(w_r, rel=1e-14) and r.omega_a == pytest.approx(w_a, rel=1e-14)
    A, B, Cq, _, _, _ = twomass.continuous(spec)
    ev = np.linalg.eigvals(A)
    moving = ev[np.abs(ev) > 1e-6 * w_r]
    # the only nonzero eigenvalues: the undamped resonance +-j omega_r; the rest, the rigid-body modes, at 0
    assert len(moving) == 2 and np.allclose(sorted(moving.imag), [-w_r, w_r], rtol=1e-12, atol=0)
    assert np.all(np.abs(moving.real) < 1e-9 * w_r)

    def gain(Cq, w, axis=0):
        return abs((Cq @ np.linalg.solve(1j * w * np.eye(len(A)) - A, B))[axis, axis])
    # the motor encoder: tau -> q_m vanishes at the anti-resonance (the load swings against the torque, the
    # motor stands still), and rises without bound at the resonance
    near = gain(Cq, 0.9 * w_a)
    assert gain(Cq, w_a) < 1e-9 * near
    assert gain(Cq, w_r * (1 + 1e-6)) > 1e4 * gain(Cq, 0.5 * w_r)
    # the load encoder: no zero there (tau -> q_l is k / (s^2 (J_m J_l s^2 + k J)))
    _, _, Cq_load, _, _, _ = twomass.continuous(spec_of(k, encoder="load"))
    assert gain(Cq_load, w_a) == pytest.approx(k / (w_a ** 2 * abs(-JM * JL * w_a ** 2 + k * J)), rel=1e-9)


def test_the_sampled_plant_is_the_exact_zero_order_hold():
    spec = spec_of(100.0, damping=0.02)
    p = twomass.sampled(spec)
    ts = spec.sample_time
    rng = np.random.default_rng(3)
    z0, tau = rng.normal(size=p.A.shape[0]), rng.normal(size=spec.n)
    sol = scipy.integrate.solve_ivp(lambda t, z: p.A_continuous @ z + p.B_continuous @ tau, (0, ts), z0,
                                    method="DOP853", rtol=1e-13, atol=1e-15)
    assert np.allclose(sol.y[:, -1], p.A @ z0 + p.B @ tau, rtol=1e-10, atol=1e-13)
    # its poles: exp(s Ts) for the roots s of s^2 + c s + omega_r^2, c = d (1/J_m + 1/J_l), and 1 for the rest
    w_r, _ = closed_form(100.0)
    c = 0.02 * (1 / JM + 1 / JL)
    s = np.roots([1.0, c, w_r ** 2])
    z = np.linalg.eigvals(p.A)
    moving = z[np.abs(z - 1) > 1e-9]
    assert np.allclose(sorted(moving, key=np.imag), sorted(np.exp(s * ts), key=np.imag), rtol=1e-12)


def _fit_frequency(t, y, guess):
    """The angular frequency of the best least-squares fit y = a + b cos(w t) + c sin(w t), near `guess`."""
    def residual(w):
        M = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
        return float(np.linalg.lstsq(M, y, rcond=None)[1][0])
    return scipy.optimize.minimize_scalar(residual, bounds=(0.97 * guess, 1.03 * guess), method="bounded",
                                          options={"xatol": guess * 1e-10}).x


FREE = {"duration: 0.5": "duration: 0.05",
        "reference: {type: constant, value: [0.1, 0.2]}":
            "reference: {type: constant, value: [0, 0]}\n  events: [{at: 0, axis: 0, fault: drive_lost}]",
        "encoder: ENC}": "encoder: ENC, step_disturbance: {at: 0, torque: [0.05, 0]}}"}


@pytest.mark.parametrize("stiffness", [100.0, 2.0e5])
def test_the_simulated_free_response_rings_at_the_resonance(stiffness):
    """Axis q1's drive lost from the start, a load torque stepped on its load: the shaft's twist rings at
    omega_r, undamped. At 2e5 N m/rad the resonance (3.3 kHz) is a third of the sample rate: the simulation
    substeps (Plant.substeps) and still rings at it."""
    spec = spec_of(stiffness, **FREE)
    true = tuple(ax.inertia * s for ax, s in zip(spec.axes, spec.simulation.plant.inertia_scale))
    steps = spec.simulation.plant.substeps(true, spec.sample_time)
    w_r, _ = closed_form(stiffness)
    assert steps == max(1, math.ceil(20 * spec.sample_time * w_r / (2 * math.pi)))
    assert (steps > 1) == (stiffness > 1e4)
    r = simulate(syncgen.design(spec))
    header = r.csv.splitlines()[0].split(",")
    q_load = np.loadtxt(r.csv.splitlines()[1:], delimiter=",", ndmin=2)[:, header.index("q_load_q1")]
    twist = r.trace.q[:, 0] - q_load
    assert np.ptp(twist) > 0                                # it moves
    # RK4 turns the oscillation by the phase of its amplification factor R(jx), x = h w_r, per substep h: it
    # rings at that rate, within (x^4 / 120) w_r of w_r; 20 substeps per period (x <= 2 pi / 20) bound it to 8e-5
    x = w_r * spec.sample_time / steps
    ringing = np.angle(1 - x ** 2 / 2 + x ** 4 / 24 + 1j * (x - x ** 3 / 6)) / (spec.sample_time / steps)
    assert abs(ringing - w_r) <= (math.pi / 10) ** 4 / 120 * w_r
    assert _fit_frequency(r.trace.t, twist, w_r) == pytest.approx(ringing, rel=1e-6)   # the fit, on a decaying ring
    # the rigid axis and the rigid load columns: q2 moves as one
    assert np.array_equal(r.trace.q[:, 1], np.loadtxt(r.csv.splitlines()[1:], delimiter=",", ndmin=2)[:, header.index("q_load_q2")])


def test_the_q_columns_are_the_encoder_side():
    for encoder in ("motor", "load"):
        r = simulate(syncgen.design(spec_of(100.0, 1e-3, encoder, **{"duration: 0.5": "duration: 0.2"})))
        lines = r.csv.splitlines()
        header, data = lines[0].split(","), np.loadtxt(lines[1:], delimiter=",", ndmin=2)
        assert header[-1] == "status" and header[-3:-1] == ["q_load_q1", "q_load_q2"]
        same = np.array_equal(r.trace.q[:, 0], data[:, header.index("q_load_q1")])
        assert same == (encoder == "load"), encoder
    # a rigid spec's CSV keeps its columns
    rigid = syncgen.spec.loads(BASE.replace(", load_inertia: [5.0e-4, 0], stiffness: STIFF, damping: DAMP, "
                                            "encoder: ENC", ""), "rigid.yaml")
    assert "q_load" not in simulate(syncgen.design(rigid)).csv.splitlines()[0]


def test_a_very_stiff_shaft_is_the_rigid_plant():
    """Continuous, the compliant plant's transfer over the rigid one is 1 - (w/w_a)^2 (J_l / J) + ... below the
    anti-resonance; sampled under the held torque, the resonance adds a part of relative size about
    4 (J_l / J_m) / (w_r Ts)^2 at every frequency (its ZOH residue 2 (1 - cos w_r Ts) / w_r^2 against the rigid
    Ts^2 / 2), and where it aliases, a peak: undamped, the resonance of k = 1e9 N m/rad (w_r Ts = 210) folds to
    4.2 kHz, below Nyquist. A real shaft damps it: at 5% (d = 61 N m s/rad) the aliased mode decays by
    exp(-0.05 w_r Ts) = 3e-5 a sample and leaves no peak. Then the bounds are 6.5e-5 + (w / w_a)^2 <= 8.5e-5
    below 1 kHz, where the crossovers and the peaks lie, and 5.6e-4 up to Nyquist; the tolerances are twice them."""
    spec = spec_of(1.0e9, damping=61.0)
    d = syncgen.design(spec)
    (rigid_label, rigid), (_, flex) = margins.plants(spec)[1:]
    assert rigid_label == "simulated_inertia"
    for name, where, b, c in margins.directions(d):
        m_r = margins.loop_margins(d, name, where, b, c, "simulated_inertia", rigid)
        m_f = margins.loop_margins(d, name, where, b, c, "compliant", flex)
        omega = m_r.omega
        z = np.exp(1j * omega * spec.sample_time)
        L_r, L_f = (margins.response(*margins.broken_loop(d, b, c, p), z) for p in (rigid, flex))
        # from 1 Hz: below it |L| passes 1e6 and the solve at z near the loop's poles at 1 (cond ~ |z - 1|^-2)
        # leaves both responses a few digits only
        above = omega > 2 * math.pi
        low = above & (omega < 2 * math.pi * 1000)
        (r,) = twomass.resonances(spec)
        aliased = 4 * (r.j_l / r.j_m) / (r.omega_r * spec.sample_time) ** 2
        near = aliased + (2 * math.pi * 1000 / r.omega_a) ** 2
        assert np.allclose(L_f[low], L_r[low], rtol=2 * near, atol=0), name
        assert np.allclose(L_f[above], L_r[above], rtol=2 * (aliased + (math.pi / spec.sample_time / r.omega_a) ** 2),
                           atol=0), name
        for figure in ("phase_margin", "gain_crossover", "sensitivity_peak", "gain_margin", "lower_gain_margin"):
            assert getattr(m_f, figure) == pytest.approx(getattr(m_r, figure), rel=2 * near), (name, figure)
    rho_r, rho_f = certify.certify(d, rigid).spectral_radius, certify.certify(d, flex).spectral_radius
    assert rho_f == pytest.approx(rho_r, abs=1e-9) and rho_f < 1


def test_a_very_stiff_shaft_simulates_the_rigid_plant():
    """The trajectories agree to the shaft's twist: |q_m - q_l| <= the torque it carries over k; here the peak
    drive torque over k bounds it (with 10 x for the transient's overshoot). The shaft is damped (6%): undamped,
    its resonance (w_r Ts = 5.9) would alias to 690 Hz undamped, inside the loop's band, and the loop is unstable
    there (so is the certificate at the compliant plant)."""
    text = {"duration: 0.5": "duration: 0.2"}
    spec = spec_of(1.0e6, damping=2.0, **text)
    assert certify.certify(syncgen.design(spec), margins.plants(spec)[-1][1]).stable
    undamped = spec_of(1.0e6, **text)
    assert not certify.certify(syncgen.design(undamped), margins.plants(undamped)[-1][1]).stable
    flex = simulate(syncgen.design(spec))
    rigid = simulate(syncgen.design(syncgen.spec.loads(
        BASE.replace(", load_inertia: [5.0e-4, 0], stiffness: STIFF, damping: DAMP, encoder: ENC", "")
        .replace("duration: 0.5", "duration: 0.2"), "rigid.yaml")))
    bound = 10 * max(flex.metrics.max_abs_tau) / 1.0e6
    assert np.max(np.abs(flex.trace.q - rigid.trace.q)) < bound
    assert bound < 1e-3 * 0.1                              # far below the 0.1 rad move


def _verify(path):
    return subprocess.run([sys.executable, "-m", "syncgen.cli", "verify", str(path)], capture_output=True, text=True,
                          timeout=600, cwd=ROOT)


def test_verify_fails_a_low_resonance_and_passes_the_geared_rig(tmp_path):
    soft = tmp_path / "paper4_soft.yaml"
    text = GEARED.read_text()
    assert "    stiffness: 1000\n" in text and "    damping: 0.055\n" in text
    soft.write_text(text.replace("    stiffness: 1000\n", "    stiffness: 5\n")
                    .replace("    damping: 0.055\n", "    damping: 0.001\n"))
    r = twomass.resonances(syncgen.load_spec(soft))[0]
    proc = _verify(soft)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    line = next(ln for ln in proc.stdout.splitlines() if "resonance.q1 " in ln)
    assert line.startswith("FAIL"), line
    assert f"first resonance {r.omega_r / (2 * math.pi):.4g} Hz" in line, line
    assert f"anti-resonance {r.omega_a / (2 * math.pi):.4g} Hz" in line, line
    assert "lies below the loop's crossover" in line and "the loop against the compliant plant is unstable" in line
    assert any(ln.startswith("FAIL  stability.spectral_radius.compliant") for ln in proc.stdout.splitlines())

    proc = _verify(GEARED)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("PASS  resonance.")]
    assert len(lines) == 4 and all("lies above the loop's crossover" in ln for ln in lines), lines
    assert all(f"margins.{loop}.compliant" in proc.stdout for loop in ("q1", "q4", "e_s[3]"))


@pytest.mark.parametrize("plant, path, message", [
    ("load_inertia: [1.0e-3, 3.0e-3], stiffness: 10", "simulation.plant.load_inertia[1]",
     "must be below the axis's true inertia 0.001 (inertia x inertia_scale"),
    ("load_inertia: 1.2e-3, stiffness: 10", "simulation.plant.load_inertia",
     "must be below the axis's true inertia 0.0012"),
    ("load_inertia: [-1.0e-4, 0], stiffness: 10", "simulation.plant.load_inertia[0]", "must be >= 0"),
    ("load_inertia: [5.0e-4, 0]", "simulation.plant.stiffness", "is required where load_inertia > 0 (axis 0)"),
    ("load_inertia: [5.0e-4, 0], stiffness: [0, 10]", "simulation.plant.stiffness[0]",
     "must be > 0 where load_inertia > 0"),
    ("load_inertia: [5.0e-4, 0], stiffness: [10]", "simulation.plant.stiffness", "a scalar or a list of 2 numbers"),
    ("load_inertia: [5.0e-4, 0], stiffness: 10, damping: -1", "simulation.plant.damping", "must be >= 0"),
    ("load_inertia: [5.0e-4, 0], stiffness: 10, encoder: shaft", "simulation.plant.encoder",
     "must be one of motor, load"),
    ("load_inertia: [5.0e-4, 0], stiffness: 10, encoder: [motor, belt]", "simulation.plant.encoder[1]",
     "must be one of motor, load"),
    ("load_inertia: [5.0e-4, 0], stiffness: 10, encoder: [motor]", "simulation.plant.encoder", "a list of 2"),
    ("stiffness: 10", "simulation.plant.stiffness", "simulation.plant.load_inertia (the inertia behind it) is not given"),
    ("load_inertia: 0, damping: 1", "simulation.plant.load_inertia", "is 0 on every axis"),
    ("load_inertia: [5.0e-4, 0], stiffness: 1.0e13", "simulation.plant.stiffness",
     "magnitude must lie within 1e-12 to 1e+12"),
    ("load_inertia: [5.0e-4, 0], stiffness: 1.0e11", "simulation.plant.stiffness",
     "RK4 steps per sample"),
    ("load_inertia: [5.0e-4, 0], stiffness: 1, damping: 1.0e5", "simulation.plant.damping", "RK4 steps per sample"),
])
def test_bad_values_are_located_errors(plant, path, message):
    text = BASE.replace("load_inertia: [5.0e-4, 0], stiffness: STIFF, damping: DAMP, encoder: ENC", plant)
    with pytest.raises(SpecError) as err:
        syncgen.spec.loads(text, "bad.yaml")
    assert err.value.path == path, (err.value.path, str(err.value))
    assert message in str(err.value), str(err.value)


def test_the_example_is_built():
    """generated/paper4_geared holds the example's build (test_generated checks its bytes); its rigid twin
    paper4_coupled_error's simulation is the rigid template, unchanged."""
    assert (ROOT / "generated" / "paper4_geared" / "paper4_geared_sim.c").read_text().count("#define SUBSTEPS 1 ") == 1
    assert "load_share" not in (ROOT / "generated" / "paper4_coupled_error" / "paper4_coupled_error_sim.c").read_text()


def test_a_crossover_past_a_resonance_is_judged_by_its_distance_from_minus_one():
    """python-control reports 180 + the unwrapped phase: past a collocated resonance, whose phase rises by 180 deg,
    an L at +6 deg (174 deg from -1) reads -174. The margin is the smaller phase change that reaches -1, the
    delay margin the lag (186 deg here) over the crossover; an ordinary crossover keeps python-control's figures."""
    pm, w, delay = margins.crossover_margins([40.0], [100.0])
    assert (pm, w, delay) == (40.0, 100.0, math.radians(40.0) / 100.0)
    pm, w, delay = margins.crossover_margins([40.0, -174.0], [100.0, 2000.0])
    assert pm == pytest.approx(40.0) and w == 2000.0 and delay == pytest.approx(math.radians(186.0) / 2000.0)
    pm, _, delay = margins.crossover_margins([-3.0], [100.0])      # L 3 deg past -1: 3 deg away from it
    assert pm == pytest.approx(3.0) and delay == pytest.approx(math.radians(357.0) / 100.0)
    assert margins.crossover_margins([], []) == (math.inf, None, math.inf)


def test_the_trace_has_the_loads_and_the_positions_plot_their_twist(tmp_path):
    """The geared rig's trace carries q_load (the CSV's last columns before status): at rest the motor encoder
    and the load differ by the shaft's static twist, what holds the load (its torque, the step disturbance and
    the neighbour springs between the loads) over the stiffness; the positions figure gets a second panel with
    that twist. A rigid spec's trace has no q_load."""
    from syncgen.check import plots
    spec = syncgen.load_spec(GEARED)
    result = simulate(syncgen.design(spec))
    tr, p = result.trace, spec.simulation.plant
    assert tr.q_load is not None and tr.q_load.shape == tr.q.shape
    last = tr.t >= tr.t[-1] - 1.0          # at rest, on average: the encoder's ripple shakes the shaft a little
    twist = np.mean(tr.q[last] - tr.q_load[last], axis=0)
    step = np.asarray(p.step_disturbance.torque if p.step_disturbance else np.zeros(spec.n))
    ql = np.mean(tr.q_load[last], axis=0)
    springs = p.coupling_stiffness * np.array([sum(ql[k] - ql[j] for j in (k - 1, k + 1) if 0 <= j < spec.n)
                                               for k in range(spec.n)])
    np.testing.assert_allclose(twist, (np.asarray(p.load) + step + springs) / np.asarray(p.stiffness), rtol=1e-3,
                               atol=1e-8)
    fig = plots._positions(spec, result)
    assert len(fig.axes) == 2
    rigid = simulate(syncgen.design(syncgen.load_spec(ROOT / "specs" / "paper4_sync.yaml")))
    assert rigid.trace.q_load is None
    assert len(plots._positions(syncgen.load_spec(ROOT / "specs" / "paper4_sync.yaml"), rigid).axes) == 1
