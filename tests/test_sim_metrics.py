"""The simulation's own figures of merit (templates/sim_metrics.c.j2), which sweeps read instead of a trace:
they are the figures syncgen/check/metrics.py finds in the trace of the same run, exactly."""

import math
import subprocess
import tempfile
from pathlib import Path

import pytest

from syncgen.check import sweep as sweep_mod
from syncgen.check.simulate import compile_sim, event_window, run_sim, traceless
from syncgen.emit import simmetrics
from syncgen.spec import load, loads
from syncgen.spec.model import TASK_MODES
from syncgen.synthesis.law import design

from conftest import ROOT

# the examples in a configuration-space mode (in the task modes the errors are h(q) - h_ref: the trace is read)
SPECS = sorted(p for p in (ROOT / "specs").glob("*.yaml") if load(p).coupling.mode not in TASK_MODES)
COUPLED_CONTROL = ROOT / "specs" / "paper4_coupled_control.yaml"


def _both(d, **kw):
    with tempfile.TemporaryDirectory() as tmp:
        exe = compile_sim(d, Path(tmp))
        return run_sim(d, exe, **kw), run_sim(d, exe, trace=False, **kw)


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
def test_the_simulations_metrics_are_the_traces(path):
    """Every example in a configuration-space mode: the same Metrics (settling, steady-state, sync, the event's
    peak and recovery, their window), bit for bit, with and without the trace."""
    d = design(load(path))
    assert traceless(d)
    traced, bare = _both(d)
    assert bare.trace is None and bare.csv == ""
    assert traced.metrics == bare.metrics
    assert all(a.steady_state_error > 0 for a in bare.metrics.axes)


def _variant(text: str, *edits) -> str:
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    return text


@pytest.mark.parametrize("edits", [
    (),                                                                      # window ends at the end of the run
    ((" step_disturbance: {at: 1.0,", " step_disturbance: {at: 3.2,"),),     # ... at the step disturbance
    (("events: [{at: 2.51, axis: 0, tracking: lost}]",                       # ... at the next event
      "events: [{at: 2.51, axis: 0, tracking: lost}, {at: 3.0, axis: 0, tracking: restored}]"),),
    (("acceptance: {steady_state_error_max: 1.0e-4, ", "acceptance: {"),),  # recovery band: 2% of |e(0)|
    (("peak_error_max: 1.0e-2}", "peak_error_max: 1.0e-2}\n"),
     ("reference: {type: constant, value: [1, 2, 3, 4]}",
      "reference: {type: sine, amplitude: [1, 2, 3, 4], frequency: 0.5}")),  # no settling time
], ids=["end", "disturbance", "next-event", "2%-band", "sine"])
def test_the_event_window_and_its_figures_match(edits):
    spec = loads(_variant(COUPLED_CONTROL.read_text(), *edits))
    d = design(spec)
    traced, bare = _both(d)
    assert traced.metrics == bare.metrics
    w = traced.metrics.window
    assert w is not None and (w.start, w.end) == simmetrics.window(spec)
    assert event_window(spec, None, simmetrics.last_time(spec)) == w
    assert all(a.peak_error is not None for a in bare.metrics.axes)


def test_a_sweep_without_traces_scores_as_with_them(monkeypatch):
    """12 drawn plants of the coupled-control rig: every score and figure the same either way."""
    d = design(load(COUPLED_CONTROL))
    plants, _ = sweep_mod.plan(d, 12, seed=7)
    with tempfile.TemporaryDirectory() as tmp:
        exe = compile_sim(d, Path(tmp))
        for i, p in enumerate(plants):
            sim_plant = sweep_mod._to_sim(d, p)
            a = sweep_mod.score(d, run_sim(d, exe, plant=sim_plant, tag=f".a{i}"))
            b = sweep_mod.score(d, run_sim(d, exe, plant=sim_plant, tag=f".b{i}", trace=False))
            assert a == b, i
        assert not list(Path(tmp).glob("*.csv"))


def test_a_diverged_run_scores_infinite_either_way():
    """A plant 20x lighter than the nominal: the loop diverges; both ways the score is inf."""
    d = design(load(ROOT / "specs" / "paper4_tracking.yaml"))
    plant = sweep_mod.nominal_plant(d.spec)
    plant["inertia_scale"] = [0.05] * d.spec.n
    with tempfile.TemporaryDirectory() as tmp:
        exe = compile_sim(d, Path(tmp))
        a = sweep_mod.score(d, run_sim(d, exe, plant=sweep_mod._to_sim(d, plant), tag=".a"))
        b = sweep_mod.score(d, run_sim(d, exe, plant=sweep_mod._to_sim(d, plant), tag=".b", trace=False))
    assert math.isinf(a[0]) and math.isinf(b[0])
    assert math.isnan(a[1]["steady_state_error"]) and math.isnan(b[1]["steady_state_error"])
    assert {k: v for k, v in a[1].items() if k not in ("steady_state_error", "sync_error")} == \
        {k: v for k, v in b[1].items() if k not in ("steady_state_error", "sync_error")}


def test_no_trace_is_refused_where_the_simulation_cannot_give_the_metrics(tmp_path):
    d = design(load(ROOT / "specs" / "arm2_circle.yaml"))
    with pytest.raises(ValueError):
        run_sim(d, tmp_path / "never_run", trace=False)
    d = design(load(COUPLED_CONTROL))
    with pytest.raises(ValueError):
        run_sim(d, tmp_path / "never_run", loss=(0, 1.0), trace=False)


def test_the_no_trace_run_writes_nothing(tmp_path):
    d = design(load(ROOT / "specs" / "paper4_sync.yaml"))
    exe = compile_sim(d, tmp_path)
    before = set(tmp_path.iterdir())
    proc = subprocess.run([str(exe), "--no-trace"], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0 and set(tmp_path.iterdir()) == before
    assert '"metrics": {"settling_time": [' in proc.stdout
