"""`syncgen verify`: the stability certificate against independent evidence, fault tolerance, sweep."""

import dataclasses
import importlib
import json
import re
import subprocess
import sys

import numpy as np
import pytest

import syncgen
from syncgen.toolchain import ccontroller
from syncgen.check import certify

from conftest import ROOT

verify_module = importlib.import_module("syncgen.check.verify")   # syncgen.verify is the function


def spec_of(name, edit=lambda s: s):
    return syncgen.loads_spec(edit((ROOT / "specs" / f"{name}.yaml").read_text()), source=f"{name}.yaml")


def test_spectral_radius_matches_the_decay_of_the_compiled_closed_loop():
    """Identify the dominant pole from the compiled C step in closed loop with the exact sampled
    nominal plant: the late decay rate per sample must equal the certificate's spectral radius."""
    spec = spec_of("paper4_tracking")
    cert = certify.certify(syncgen.design(spec))
    ctl = ccontroller.load(ROOT / "generated" / "paper4_tracking")
    a, ts = np.full(4, 1e-3), spec.sample_time
    q, w, ref = np.zeros(4), np.zeros(4), np.full(4, 1e-3)     # small: no saturation, linear
    norms = {}
    for k in range(40001):
        status, tau = ctl.step(q, w, ref, np.zeros(4))
        assert status == 0
        if k in (20000, 40000):
            norms[k] = np.linalg.norm(np.concatenate([q - ref, w]))
        acc = tau / a
        q, w = q + ts * w + 0.5 * ts * ts * acc, w + ts * acc
    rate = (norms[40000] / norms[20000]) ** (1 / 20000)
    assert rate == pytest.approx(cert.spectral_radius, abs=2e-7)
    assert cert.stable and not cert.neutral


def test_sample_time_past_the_stable_limit_is_reported_unstable_and_diverges():
    spec = spec_of("paper4_tracking")
    limit = certify.stability_limits(spec)["sample_time"]
    assert limit is not None and 1e-3 < limit < 0.1
    inside = dataclasses.replace(spec, sample_time=limit * 0.9)
    outside = dataclasses.replace(spec, sample_time=limit * 1.5)
    assert certify.certify(syncgen.design(inside, emit_c=False)).stable
    cert = certify.certify(syncgen.design(outside, emit_c=False))
    assert not cert.stable and cert.unstable
    # the simulation (true plant of the spec) diverges where the certificate says so
    report = syncgen.verify(outside)
    checks = {c.name: c for c in report.checks}
    assert not checks["stability.spectral_radius.nominal"].passed
    r = syncgen.simulate(outside)
    e = np.abs(r.trace.e)
    assert r.summary["rejected_steps"] > 0 or not r.summary["finite"] or e[-1].max() > 1e3 * e[0].max()
    half = dataclasses.replace(spec, sample_time=limit * 0.5)
    assert certify.certify(syncgen.design(half, emit_c=False), spec.simulation.plant.inertia_scale).stable
    r_in = syncgen.simulate(half)
    assert r_in.summary["finite"] and np.abs(r_in.trace.e[-1]).max() < np.abs(r_in.trace.e[0]).max()


def test_coupled_control_as_printed_has_n_neutral_modes_and_the_default_has_none():
    paper = spec_of("paper4_coupled_control", lambda s: s.replace("lambda: 0.8}", "lambda: 0.8, formulation: paper}"))
    default = spec_of("paper4_coupled_control")
    assert default.coupling.formulation == "neutral_free"
    c_paper = certify.certify(syncgen.design(paper))
    c_default = certify.certify(syncgen.design(default))
    assert len(c_paper.neutral) == 4 and not c_paper.unstable
    assert all(set(m.states) & {"observer.tracking", "observer.sync"} for m in c_paper.neutral)
    assert not c_default.neutral and c_default.stable


def test_neutral_free_coupled_control_improves_the_response_to_the_axis_loss(figure):
    """Before (as printed) and after (neutral_free): the loss of axis 0 at 2.51 s."""
    paper = syncgen.simulate(spec_of("paper4_coupled_control",
                                     lambda s: s.replace("lambda: 0.8}", "lambda: 0.8, formulation: paper}")))
    fixed = syncgen.simulate(spec_of("paper4_coupled_control"))
    peak_paper = max(a.peak_error for a in paper.metrics.axes)
    peak_fixed = max(a.peak_error for a in fixed.metrics.axes)
    rec_paper = max(a.recovery_time for a in paper.metrics.axes)
    rec_fixed = max(a.recovery_time for a in fixed.metrics.axes)
    figure(f"axis-0 loss: peak error {peak_paper:.3g} -> {peak_fixed:.3g} rad, "
          f"recovery {rec_paper:.3g} -> {rec_fixed:.3g} s")
    assert peak_fixed < 0.01 * peak_paper
    assert rec_fixed < 0.1 * rec_paper
    # the redundancy is kept: every axis tracks after the loss
    assert max(a.steady_state_error for a in fixed.metrics.axes) < 1e-6


def test_fault_tolerance_report():
    report = syncgen.verify(spec_of("paper4_coupled_control"))
    ft = [c for c in report.checks if c.name.startswith("fault_tolerance.")]
    assert [c.name for c in ft] == [f"fault_tolerance.q{k}" for k in range(1, 5)]
    assert all(c.passed for c in ft) and all("back within" in c.detail for c in ft)
    report = syncgen.verify(spec_of("paper4_tracking"))
    info = next(c for c in report.checks if c.name == "fault_tolerance")
    assert info.passed and info.value == "no redundancy"


def test_omega_singular_alphas_are_listed_as_a_margin():
    spec = syncgen.loads_spec((ROOT / "specs" / "gantry2.yaml").read_text().replace(
        "matrix: hadamard, alpha: 0.8", "matrix: [[1, 2], [3, 1]], alpha: 0.2"))
    report = syncgen.verify(spec)
    margin = next(c for c in report.checks if c.name == "alpha.singularity_margin")
    # Omega is singular at alpha = 1/(sqrt(6) - 1) = 0.6899: 3.45 x the chosen alpha
    assert margin.value == pytest.approx(0.6898979 / 0.2, rel=1e-5) and margin.passed


@pytest.mark.parametrize("alpha, factor", [(0.6, 2.4), (0.3, 1.2), (0.2, 1.25)])
def test_omega_singular_alpha_counts_up_and_down(alpha, factor):
    """H16: S T has the eigenvalue -4, so Omega is singular at alpha = 1/4. An alpha above it is as far
    from it (a factor down) as one below it (a factor up)."""
    text = (ROOT / "specs" / "paper4_coupled_error.yaml").read_text()
    axes = "\n".join(f"  - {{name: q{k}, inertia: 1.0e-3}}" for k in range(16))
    text = re.sub(r"axes:\n(  - .*\n)+", "axes:\n" + axes + "\n", text)
    text = text.replace("alpha: 0.8", f"alpha: {alpha}").replace("C: [250, 100, 250, 330]", "C: 250")
    text = text[:text.index("simulation:")]
    checks = {c.name: c for c in verify_module.static_checks(syncgen.design(syncgen.loads_spec(text)))}
    margin = checks["alpha.singularity_margin"]
    assert margin.value == pytest.approx(factor, rel=1e-9)
    assert margin.passed == (factor >= 2) and "alpha = 0.25" in margin.detail


def test_sweep_is_reproducible_and_finds_failures():
    # the DOB makes the response nearly independent of the inertia; with a torque limit a heavy axis
    # saturates longer and settles later, so a tight settling time fails for some plants
    wide = spec_of("paper4_coupled_error", lambda s: s.replace("inertia_scale: [0.7, 1.4]", "inertia_scale: [0.3, 3.0]")
                   .replace("inertia: 1.0e-3}", "inertia: 1.0e-3, torque_limit: 1.5}")
                   .replace("settling_time_max: 1.5", "settling_time_max: 0.62"))
    a = syncgen.verify(wide, sweep=12)
    b = syncgen.verify(wide, sweep=12)
    ra = next(c for c in a.checks if c.name == "robustness.pass_rate")
    rb = next(c for c in b.checks if c.name == "robustness.pass_rate")
    assert ra.value == rb.value and ra.detail == rb.detail          # same seed, same runs, same worst case
    assert 0 < ra.value < 1 and not ra.passed                         # wide ranges: some runs fail
    other = syncgen.verify(wide, sweep=12, seed=7)
    assert next(c for c in other.checks if c.name == "robustness.pass_rate").detail != ra.detail


def test_verify_sweep_cli_json():
    r = subprocess.run([sys.executable, "-m", "syncgen.cli", "verify", str(ROOT / "specs" / "paper4_coupled_error.yaml"),
                        "--sweep", "4", "--json"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    data = json.loads(r.stdout)
    sweep = next(c for c in data["checks"] if c["name"] == "robustness.pass_rate")
    assert sweep["value"] == 1.0 and "4 of 4 runs" in sweep["detail"] and "inertia_scale" in sweep["detail"]
