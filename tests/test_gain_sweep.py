"""The `sweep` section: gain ranges drawn by `verify --sweep N`, and `verify --plot DIR`'s pass/fail map
over two of them, whose cells agree with `verify` of those design points written out as specs."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import syncgen
from syncgen.check import sweep as sweep_mod
from syncgen.check.verify import verify
from syncgen.errors import EnvironmentProblem
from syncgen.spec.gains import gain_keys, with_gains
from syncgen.spec.loader import loads

ROOT = Path(__file__).resolve().parent.parent
BASE = (ROOT / "specs" / "paper4_coupled_error.yaml").read_text().replace("duration: 5", "duration: 3")
# K x0.1 never settles (no figure), K x0.32 settles too late (fails), K x1 passes; C hardly matters
MAP = BASE + ("sweep:\n  gains:\n    control.law.K: [0.1, 1]\n    control.C: [0.5, 2]\n"
              "  map: [control.law.K, control.C]\n  grid: 3\n")
SIM_CHECKS = ("simulation.finite", "simulation.rejected_steps", "acceptance.")


def _written_out(fk: float, fc: float) -> str:
    """The design point (K x fk, C x fc) as a spec of its own, without a sweep section."""
    spec = loads(MAP)
    K = spec.control.law.gain[0] * fk
    C = ", ".join(repr(c * fc) for c in spec.control.C)
    text = BASE.replace("law: {type: linear, K: 6.5}", f"law: {{type: linear, K: {K!r}}}")
    return re.sub(r"C: \[250, 100, 250, 330\]", f"C: [{C}]", text)


@pytest.fixture(scope="module")
def mapped(tmp_path_factory):
    out = tmp_path_factory.mktemp("plots") / "maps"           # made by verify
    report = verify(loads(MAP), plot_dir=out)
    return report, out


def test_map_png_is_written_and_reported(mapped):
    report, out = mapped
    png = out / "paper4_coupled_error_gain_map.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    check = next(c for c in report.checks if c.name == "robustness.gain_map")
    assert check.path == "sweep.map" and check.value == pytest.approx(3 / 9) and str(png) in check.detail
    assert "control.law.K passes from x1 to x1 (at control.C x1)" in check.detail
    assert "control.C passes from x0.5 to x2 (at control.law.K x1)" in check.detail


@pytest.mark.parametrize("i, j, passes", [(2, 1, True), (1, 1, False), (0, 2, False)])
def test_map_cells_agree_with_verify_of_the_point(i, j, passes):
    from syncgen.check.sweepgain import axes_of, gain_map
    spec = loads(MAP)
    m = gain_map(syncgen.design(spec))
    xs, ys = axes_of(spec)
    assert bool(m.passed[j, i]) is passes
    single = verify(loads(_written_out(xs[i], ys[j])))
    sim = [c for c in single.checks if c.name.startswith(SIM_CHECKS)]
    assert sim and all(c.passed for c in sim) is passes


def test_without_a_map_plot_says_so(tmp_path):
    report = verify(loads(BASE), plot_dir=tmp_path)
    check = next(c for c in report.checks if c.name == "robustness.gain_map")
    assert check.value == "no map" and check.passed
    names = sorted(p.name for p in tmp_path.iterdir())       # the margins' Bode and Nyquist plots, no map
    assert names and all("_bode_" in n or "_nyquist_" in n for n in names), names


def test_unwritable_plot_folder_is_refused_before_the_work(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(EnvironmentProblem, match="cannot write the plots"):
        verify(loads(MAP), plot_dir=blocker)


def test_sweep_draws_the_gains_too():
    spec = loads(MAP.replace("K: [0.1, 1]", "K: [0.2, 1]"))
    d = syncgen.design(spec)
    _, gains = sweep_mod.plan(d, 20, 1)
    k = np.array([g["control.law.K"] for g in gains])
    assert k.min() >= 0.2 and k.max() <= 1 and len(set(k)) == 20
    report = verify(spec, sweep=6)
    check = next(c for c in report.checks if c.name == "robustness.pass_rate")
    assert check.path == "simulation.uncertainty, sweep.gains"
    assert "and the gains (factors on the spec's):\ncontrol.law.K: x" in check.detail
    again = verify(spec, sweep=6)
    assert next(c for c in again.checks if c.name == "robustness.pass_rate").detail == check.detail
    assert 0 < check.value < 1               # K x0.2 .. x0.4 settle too late: some design points fail


def test_with_gains_scales_every_axis_and_only_that_gain():
    spec = loads(MAP.replace("\nsensors:", "\ndisturbance_observer: {gain: 2500}\nsensors:", 1))
    point = with_gains(spec, {"control.C": 2.0, "coupling.alpha": 0.5, "disturbance_observer.gain": 3.0,
                              "sensors.estimator.bandwidth": 1.5})
    assert point.control.C == (500, 200, 500, 660) and point.coupling.alpha == (0.4,) * 4
    assert point.dob_gain == (7500,) * 4 and point.control.law == spec.control.law
    assert point.sensors.bandwidth == (300,) * 4 and point.sensors.estimator == spec.sensors.estimator
    assert set(gain_keys(spec)) == {"disturbance_observer.gain", "control.C", "control.law.K",
                                    "control.observer_gain", "coupling.alpha", "sensors.estimator.bandwidth"}


def test_coupled_control_has_its_sync_loop_and_lambda():
    spec = loads((ROOT / "specs" / "paper4_coupled_control.yaml").read_text())
    keys = gain_keys(spec)
    assert {"control.sync.C", "control.sync.observer_gain", "coupling.lambda"} <= set(keys)
    point = with_gains(spec, {"coupling.lambda": 2.0, "control.sync.C": 0.5})
    assert point.coupling.lam == 2 * spec.coupling.lam and point.control == spec.control
    assert point.sync.C == tuple(c * 0.5 for c in spec.sync.C)
