"""`syncgen tune`: from a requirement to verified gains (check/tune.py, docs/derivation.md "Tuning from a
requirement"). The figures of the issue are printed by benchmarks/tune_figures.py; these tests check the
mechanism: the rules' closed forms, a tuned spec that verifies and settles where asked, an infeasible request
named with its limit, the spec's text kept but for the gains, and random specs within the format's ranges."""

import difflib
import math
import random
import subprocess
import sys

import numpy as np
import pytest

import syncgen
from syncgen import api
from syncgen.check import tune
from syncgen.check.verify import verify
from syncgen.spec.loader import loads

from conftest import ROOT

RIG = ROOT / "specs" / "paper4_coupled_error.yaml"


def run(*args):
    return subprocess.run([sys.executable, "-m", "syncgen.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=600)


def test_the_double_pole_rules_are_the_closed_forms():
    # (1 + x) e^-x = 0.02 at the settling factor; |p^2 / (j w + p)^2| = 1/sqrt 2 at the bandwidth factor
    x = tune.SETTLING_FACTOR
    assert (1 + x) * math.exp(-x) == pytest.approx(0.02, rel=1e-4)
    w = tune.BANDWIDTH_FACTOR
    assert 1.0 / (1.0 + w * w) == pytest.approx(1 / math.sqrt(2), rel=1e-12)
    p = tune.pole(settling_time=0.36)
    assert tune.settling_of(p) == pytest.approx(0.36)
    assert tune.bandwidth_of(tune.pole(bandwidth_hz=3.0)) == pytest.approx(3.0)
    # the response e(t) = e0 (1 + p t) e^-pt of C = K = p settles (last exit from 2 %) at SETTLING_FACTOR / p
    t = np.linspace(0, 2, 200001)
    e = (1 + p * t) * np.exp(-p * t)
    assert t[np.nonzero(e > 0.02)[0][-1]] == pytest.approx(0.36, rel=1e-4)


@pytest.fixture(scope="module")
def rig_tuned():
    return api.tune(syncgen.load_spec(RIG), RIG.read_text(), settling_time=0.36)


def test_the_rig_tuned_for_table_4s_fastest_settling_time_settles_there_and_verifies(rig_tuned):
    assert rig_tuned.report.passed
    tuned = loads(rig_tuned.text)
    assert tuned.control.C == tuned.control.law.gain == (pytest.approx(tune.pole(settling_time=0.36), rel=1e-5),) * 4  # 6 digits
    result = api.simulate(tuned)
    for axis in result.metrics.axes:
        assert axis.settling_time == pytest.approx(0.36, rel=0.10), axis
    assert "limiting constraint" in tune.summary(rig_tuned)


def test_the_tuned_text_differs_from_the_spec_only_in_the_gains(rig_tuned):
    before, after = RIG.read_text().splitlines(), rig_tuned.text.splitlines()
    changed = [line for line in difflib.ndiff(before, after) if line[:2] in ("- ", "+ ")]
    keys = {line[2:].split(":")[0].strip() for line in changed if not line[2:].startswith("#")}
    assert keys <= {"C", "law", "observer_gain", "estimator"}, changed
    assert [line for line in changed if line.startswith("+ #")] == ["+ " + after[0]]   # the header only
    # the user's comments stay, also on the changed lines
    assert "# Table 3, K_z" in rig_tuned.text and "# the rig's 35 kHz loop" in rig_tuned.text


def test_an_infeasible_request_names_its_limit_and_the_best_feasible_and_writes_nothing(tmp_path):
    out = tmp_path / "tuned.yaml"
    r = run("tune", RIG, "--bandwidth", 2000, "-o", out)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "limited by" in r.stderr and "the best feasible found is bandwidth" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_the_best_feasible_bandwidth_is_feasible_and_a_little_more_is_not():
    spec, text = syncgen.load_spec(RIG), RIG.read_text()
    d0 = syncgen.design(spec, emit_c=False)
    p = tune.pole(bandwidth_hz=2000)
    best = tune.best_pole(spec, text, d0, p, None)
    assert best is not None and best < p
    assert tune.screen(spec, text, d0, best, None)[0] is not None
    assert tune.screen(spec, text, d0, best * 1.1, None)[0] is None


def test_requests_tune_cannot_do_exit_2_naming_the_key():
    r = run("tune", ROOT / "specs" / "paper4_sliding.yaml", "--bandwidth", 1)
    assert r.returncode == 2 and "control.law.type" in r.stderr and "linear law" in r.stderr, r.stderr
    r = run("tune", RIG, "--bandwidth", 1, "--sync-bandwidth", 20)
    assert r.returncode == 2 and "coupling.mode" in r.stderr, r.stderr
    r = run("tune", RIG)
    assert r.returncode == 2 and "--bandwidth" in r.stderr


def test_sync_bandwidth_sets_the_difference_coordinates_and_the_tracking_spec_gets_one_pole(tmp_path):
    out = tmp_path / "sync.yaml"
    r = run("tune", ROOT / "specs" / "paper4_slow_sync.yaml", "--bandwidth", 0.5, "--sync-bandwidth", 10, "-o", out)
    assert r.returncode == 0, r.stdout + r.stderr
    s = syncgen.load_spec(out)
    p, ps = tune.pole(bandwidth_hz=0.5), tune.pole(bandwidth_hz=10)
    # H4's first row is the common mode (it sums to 4), the other three are differences (they sum to 0)
    assert s.control.C == pytest.approx((p, ps, ps, ps), rel=1e-5)
    assert s.control.law.gain == pytest.approx((p, ps, ps, ps), rel=1e-5)
    assert "verify: all" in r.stdout and f"wrote {out}" in r.stdout
    # each axis mixes the slow common mode and the fast differences: its predicted settling time (the
    # coordinates' double poles through T^-1) is the simulated one, and later than the common pole's 5.83 / p
    predicted = tune.axis_settling(s, syncgen.design(s, emit_c=False), p, ps)
    simulated = [a.settling_time for a in api.simulate(s).metrics.axes]
    assert simulated == pytest.approx(list(predicted), rel=0.02)
    assert predicted.max() > tune.settling_of(p) * 1.1


def _random_spec(rng: random.Random) -> str:
    """A spec drawn within the format's ranges: 1-4 axes, tracking / sync / coupled_error, with or without
    encoders, a step or a sine, loads and friction."""
    n = rng.choice([1, 2, 2, 4])
    mode = "tracking" if n == 1 else rng.choice(["tracking", "sync", "coupled_error"])
    ts = 10 ** rng.uniform(-4.5, -3)
    inertia = 10 ** rng.uniform(-4, 0)
    limit = inertia * 10 ** rng.uniform(2.5, 4)
    axes = "\n".join(f"  - {{name: a{k}, inertia: {inertia * rng.uniform(0.8, 1.2):.4g}, torque_limit: {limit:.4g}}}"
                     for k in range(n))
    coupling = {"tracking": "{mode: tracking}", "sync": "{mode: sync, matrix: hadamard}",
                "coupled_error": "{mode: coupled_error, matrix: hadamard, alpha: 0.5}"}[mode]
    sensors = (f"sensors: {{counts_per_rev: {rng.choice([4096, 131072, 1048576])}, counter_bits: 32, "
               f"estimator: {{type: {rng.choice(['observer', 'pll'])}, bandwidth: 300}}}}\n"
               if rng.random() < 0.5 else "disturbance_observer: {gain: 500}\n")
    scale = ", ".join(f"{rng.uniform(0.8, 1.25):.3f}" for _ in range(n))
    load = ", ".join(f"{limit * rng.uniform(-0.05, 0.05):.4g}" for _ in range(n))
    if rng.random() < 0.5:
        reference = "{type: constant, value: [" + ", ".join(f"{rng.uniform(0.1, 1):.3f}" for _ in range(n)) + "]}"
    else:
        reference = f"{{type: sine, amplitude: [{', '.join(['0.2'] * n)}], frequency: 0.5}}"
    return (f"syncgen: 1\nname: random_tune\nsample_time: {ts:.4g}\naxes:\n{axes}\n{sensors}coupling: {coupling}\n"
            f"control:\n  C: 10\n  law: {{type: linear, K: 10}}\n  observer_gain: 100\n"
            f"simulation:\n  duration: 2\n  plant: {{inertia_scale: [{scale}], viscous: {inertia:.3g}, "
            f"coulomb: {limit * 0.01:.3g}, load: [{load}]}}\n  reference: {reference}\n")


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_tune_on_random_specs_gives_a_verified_spec_or_a_named_infeasibility(seed):
    rng = random.Random(seed)
    text = _random_spec(rng)
    spec = loads(text)
    bandwidth = 10 ** rng.uniform(-0.5, 1.5)
    try:
        tuned = api.tune(spec, text, bandwidth=bandwidth)
    except tune.Infeasible as exc:
        assert exc.exit_code == 1 and exc.limit and ("limited by" in exc.message or "fail verify" in exc.message)
        return
    # what tune returns verifies again from its text alone
    assert tuned.report.passed and verify(loads(tuned.text)).passed


# one example of each kind tune meets: tracking with a DOB, sync, coupled control, encoders with the observer
# estimator, a task mode, a supervisor (the rig and the slow sync spec are tuned above)
LINEAR_EXAMPLES = [ROOT / "specs" / f"{name}.yaml" for name in
                   ("paper4_tracking", "paper4_sync", "paper4_coupled_control", "gantry2", "arm2_circle",
                    "gantry2_supervised")]


@pytest.mark.parametrize("path", LINEAR_EXAMPLES, ids=lambda p: p.stem)
def test_tune_on_the_examples_at_their_own_slow_pole_verifies_or_names_its_limit(path):
    """Each example asked for the bandwidth of its own slowest pole (min of C and K): a verified spec whose
    gains are the rules', or an infeasibility naming its limit."""
    spec = syncgen.load_spec(path)
    slowest = min(min(spec.control.C), min(spec.control.law.gain))
    try:
        tuned = api.tune(spec, path.read_text(), bandwidth=tune.bandwidth_of(slowest))
    except tune.Infeasible as exc:
        assert exc.limit and ("limited by" in exc.message or "fail verify" in exc.message), exc.message
        return
    assert tuned.report.passed
    assert loads(tuned.text).control.C == pytest.approx((slowest,) * spec.n, rel=1e-5)
