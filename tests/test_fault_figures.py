"""Honest fault figures: the peak error and the recovery time belong to the event they follow, and are
measured from it to the next cause (the next event, or a step disturbance after it), not past it;
`fault_tolerance` can fail on `acceptance.recovery_time_max`; the one-loop modes suggest only what
they can do.

The new user's case: the rig in coupled control, axis 0 lost at 2.5 s, a step disturbance at 4.0 s.
The old figures ("back within 2e-05 rad after 1.58 s") were the disturbance's."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pytest

import syncgen
from syncgen.check import metrics
from syncgen.check.simulate import compile_sim, report_text, run_sim
from syncgen.check.verify import _fault_tolerance
from syncgen.errors import SpecError

from conftest import ROOT

BASE = (ROOT / "specs" / "paper4_coupled_control.yaml").read_text()


def rig(step: float = 4.0, band: str = "2.0e-5", limit: float | None = None, paper: bool = False,
        events: str = "[{at: 2.5, axis: 0, tracking: lost}]") -> str:
    """The new user's spec: the rig, axis 0 lost at 2.5 s, the step disturbance at `step`; `paper`:
    coupling.formulation paper, whose loss is a real bump (5.6e-3 rad) that takes a while to recover."""
    text = BASE.replace("step_disturbance: {at: 1.0,", f"step_disturbance: {{at: {step},")
    text = text.replace("events: [{at: 2.51, axis: 0, tracking: lost}]", f"events: {events}")
    text = text.replace("acceptance: {steady_state_error_max: 1.0e-4,", f"acceptance: {{steady_state_error_max: {band},"
                        + (f" recovery_time_max: {limit}," if limit is not None else ""))
    if paper:
        text = text.replace("lambda: 0.8}", "lambda: 0.8, formulation: paper}")
    assert text.count("at: 2.5,") == 1 and f"at: {step}," in text
    return text


def checks(report, prefix: str) -> list:
    return [c for c in report.checks if c.name.startswith(prefix)]


# --- the window, on made-up series --------------------------------------------------------------

def test_the_window_ends_at_the_next_cause():
    w = metrics.recovery_window
    assert w(None, (), 4.0, 5.0) is None
    assert w(2.5, (), 4.0, 5.0) == metrics.Window(2.5, 4.0, metrics.STEP_DISTURBANCE)
    assert w(2.5, (3.0,), 4.0, 5.0) == metrics.Window(2.5, 3.0, metrics.NEXT_EVENT)
    assert w(2.5, (4.5,), 4.0, 5.0) == metrics.Window(2.5, 4.0, metrics.STEP_DISTURBANCE)
    # a disturbance before (or at) the event is part of the state the event meets, not a later cause
    assert w(2.5, (), 1.0, 5.0) == metrics.Window(2.5, 5.0, metrics.END_OF_RUN)
    assert w(2.5, (2.5,), 2.5, 5.0) == metrics.Window(2.5, 5.0, metrics.END_OF_RUN)
    assert w(2.5, (), 6.0, 5.0) == metrics.Window(2.5, 5.0, metrics.END_OF_RUN)


T = np.arange(11) * 0.1          # 0 .. 1 s


def _one(e, event, end=None, band=0.1):
    return metrics.compute(T, np.array(e, dtype=float).reshape(-1, 1), ["q1"], False, event, [0.0], band=band,
                           window_end=end, ended_by=metrics.STEP_DISTURBANCE)


def test_what_follows_the_window_is_not_the_events():
    # the event at 0.2 s: out of the band until 0.4 s; a disturbance at 0.6 s knocks it out again
    e = [0, 0, 0.5, 0.3, 0.05, 0.01, 0.01, 0.9, 0.4, 0.2, 0.2]
    assert _one(e, 0.2).axes[0].recovery_time is None      # to the end of the run: the disturbance's, never back
    m = _one(e, 0.2, end=0.6)
    a = m.axes[0]
    assert math.isclose(a.recovery_time, 0.4 - 0.2) and a.peak_error == 0.5
    assert m.window == metrics.Window(0.2, 0.6, metrics.STEP_DISTURBANCE) and a.recovery_band == 0.1
    assert m.as_dict()["recovery_window"] == {"from": 0.2, "to": 0.6, "until": metrics.STEP_DISTURBANCE}
    assert {"recovery_time", "peak_error"} <= set(m.as_dict()["axes"][0])


def test_not_back_before_the_window_ends_is_none():
    e = [0, 0, 0.5, 0.3, 0.2, 0.15, 0.01, 0.01, 0.01, 0.01, 0.01]
    assert _one(e, 0.2, end=0.5).axes[0].recovery_time is None
    assert math.isclose(_one(e, 0.2).axes[0].recovery_time, 0.6 - 0.2)


def test_an_error_that_never_leaves_the_band_recovers_at_once():
    # not at the first recorded sample after the event
    assert _one([0.01] * 11, 0.25).axes[0].recovery_time == 0.0


# --- the new user's rig -------------------------------------------------------------------------

def test_the_new_users_recovery_is_the_losss_not_the_disturbances():
    spec = syncgen.loads_spec(rig(), source="new_user.yaml")
    d = syncgen.design(spec)
    with tempfile.TemporaryDirectory() as tmp:
        exe = compile_sim(d, Path(tmp))
        r = run_sim(d, exe)
        lost_q3 = run_sim(d, exe, loss=(2, 2.5))       # fault_tolerance's run for q3: the disturbance hits q3
    assert r.metrics.window == metrics.Window(2.5, 4.0, metrics.STEP_DISTURBANCE)
    assert all(a.recovery_time is not None and a.recovery_time < 4.0 - 2.5 for a in r.metrics.axes)
    assert all(a.peak_error < 2e-5 for a in r.metrics.axes)
    # measured past 4.0 s, the figure would be the disturbance's, as the new user saw (1.58 s)
    b = lost_q3.trace
    past = metrics.compute(b.t, b.e, [ax.name for ax in spec.axes], True, 2.5, [0] * 4, band=2e-5)
    assert past.window.until == metrics.END_OF_RUN and past.axes[2].recovery_time > 4.0 - 2.5
    assert lost_q3.metrics.axes[2].recovery_time < 4.0 - 2.5
    text = report_text(spec, r)
    assert "from the event at 2.5 s to the step disturbance at 4 s" in text

    report = syncgen.verify(spec)
    ft = checks(report, "fault_tolerance.")
    assert len(ft) == 4
    for c in ft:
        assert isinstance(c.value, float) and c.value < 4.0 - 2.5, c
        assert "to the step disturbance at 4 s" in c.detail and "back within 2e-05 rad" in c.detail


def test_recovery_time_max_holds_every_loss_and_the_event():
    """The paper's formulation: the loss is a bump the loop takes 0.3-0.9 s to recover from."""
    low = syncgen.verify(syncgen.loads_spec(rig(band="1.0e-4", limit=0.2, paper=True), source="low.yaml"))
    ft, acc = checks(low, "fault_tolerance."), checks(low, "acceptance.recovery_time.")
    assert [c.name for c in acc] == [f"acceptance.recovery_time.q{k}" for k in range(1, 5)]
    assert len(ft) == 4 and not any(c.passed for c in ft) and not any(c.passed for c in acc)
    for c in ft:
        assert 0.2 < c.value < 4.0 - 2.5 and c.threshold.startswith("<= 0.2 s")
        assert c.path == "acceptance.recovery_time_max"
    for c in acc:
        assert c.passed == (c.value <= 0.2) and "to the step disturbance at 4 s" in c.detail
        assert "(acceptance.steady_state_error_max)" in c.detail

    high = syncgen.verify(syncgen.loads_spec(rig(band="1.0e-4", limit=1.2, paper=True), source="high.yaml"))
    ft, acc = checks(high, "fault_tolerance."), checks(high, "acceptance.recovery_time.")
    assert len(ft) == 4 and all(c.passed for c in ft) and len(acc) == 4 and all(c.passed for c in acc)
    assert [c.value for c in ft] == [c.value for c in checks(low, "fault_tolerance.")]


def test_not_recovered_before_the_disturbance_is_none():
    spec = syncgen.loads_spec(rig(step=2.7, band="1.0e-4", limit=1.2, paper=True), source="early.yaml")
    report = syncgen.verify(spec)
    ft, acc = checks(report, "fault_tolerance."), checks(report, "acceptance.recovery_time.")
    assert len(ft) == 4 and all(c.value == "none" and not c.passed for c in ft)
    assert all("not back within 0.0001 rad" in c.detail and "before the step disturbance at 2.7 s" in c.detail
               for c in ft)
    assert len(acc) == 4 and all(c.value == "none" and not c.passed for c in acc)
    r = syncgen.simulate(spec)
    assert all(a.recovery_time is None for a in r.metrics.axes)
    row = report_text(spec, r).splitlines()[2].split()
    assert row[0] == "q1" and "none" in row


def test_the_next_event_ends_the_window_too():
    spec = syncgen.loads_spec(rig(band="1.0e-4", paper=True, events="[{at: 2.5, axis: 0, tracking: lost}, "
                                  "{at: 2.6, axis: 0, tracking: restored}]"), source="restored.yaml")
    m = syncgen.simulate(spec).metrics
    assert m.window == metrics.Window(2.5, 2.6, metrics.NEXT_EVENT)
    assert all(a.recovery_time is None for a in m.axes)    # the bump is not over 0.1 s after the loss


# --- what the one-loop modes say ----------------------------------------------------------------

@pytest.mark.parametrize("name", ["arm2_circle", "dual_arm_sync", "gantry2_task"])
def test_task_modes_do_not_suggest_coupled_control(name):
    spec = syncgen.load_spec(ROOT / "specs" / f"{name}.yaml")
    [c] = _fault_tolerance(syncgen.design(spec, emit_c=False), None)
    assert c.name == "fault_tolerance" and c.passed and c.threshold == "info"
    assert "coupled_control" not in c.detail
    assert "disturbance compensation only" in c.detail and "the task modes have no redundant loop" in c.detail


def test_configuration_modes_suggest_coupled_control():
    spec = syncgen.load_spec(ROOT / "specs" / "paper4_tracking.yaml")
    [c] = _fault_tolerance(syncgen.design(spec, emit_c=False), None)
    assert c.detail.startswith("mode 'tracking' has one loop: a lost axis controller leaves that axis with "
                               "disturbance compensation only")
    assert c.detail.endswith("use coupled_control for redundancy")


# --- the key --------------------------------------------------------------------------------------

def test_recovery_time_max_is_read():
    spec = syncgen.loads_spec(rig(limit=0.5))
    assert spec.acceptance.recovery_time_max == 0.5
    assert syncgen.loads_spec(BASE).acceptance.recovery_time_max is None
    # coupled_control without an event: fault_tolerance's losses are what it holds
    no_event = rig(limit=0.5).replace("  events: [{at: 2.5, axis: 0, tracking: lost}]\n", "")
    no_event = no_event.replace(", peak_error_max: 1.0e-2", "")
    assert "events" not in no_event and "peak_error_max" not in no_event
    assert syncgen.loads_spec(no_event).acceptance.recovery_time_max == 0.5
    for bad in ("0", "-1", "'fast'"):
        with pytest.raises(SpecError) as err:
            syncgen.loads_spec(rig().replace("sync_error_max:", f"recovery_time_max: {bad}, sync_error_max:"))
        assert err.value.path == "acceptance.recovery_time_max"


def test_without_an_event_a_one_loop_mode_is_refused():
    """The loader says the mode (`redundant`); a task mode is refused in any case (tests/bad_specs)."""
    from syncgen.spec.reader import Ctx
    from syncgen.spec.scenario import read_acceptance
    spec = syncgen.load_spec(ROOT / "specs" / "paper4_tracking.yaml")
    sim = spec.simulation
    assert not sim.events
    ctx = Ctx({}, "t.yaml")
    with pytest.raises(SpecError, match="measured only after an event.*use mode coupled_control"):
        read_acceptance(ctx, {"recovery_time_max": 0.5}, sim, spec.axes, False, "double", None, redundant=False)
    assert read_acceptance(ctx, {"recovery_time_max": 0.5}, sim, spec.axes, False, "double", None,
                           redundant=True).recovery_time_max == 0.5
    with pytest.raises(SpecError, match="the task modes have no redundant loop"):
        read_acceptance(ctx, {"recovery_time_max": 0.5}, sim, spec.axes, True, "double", None)


def test_a_limit_with_nothing_to_recover_from_fails_verify():
    """Defence behind the loader: a one-loop mode's recovery_time_max without an event (which the
    loader refuses once it says the mode) fails its check rather than passing unmeasured."""
    import dataclasses

    from syncgen.check.verify import _recovery_acceptance
    spec = syncgen.load_spec(ROOT / "specs" / "paper4_tracking.yaml")
    spec = dataclasses.replace(spec, acceptance=dataclasses.replace(spec.acceptance, recovery_time_max=0.5))
    m = metrics.compute(T, np.zeros((T.size, 4)), [ax.name for ax in spec.axes], True, None, [0.0] * 4)
    [c] = _recovery_acceptance(spec, m, 0.5)
    assert c.name == "acceptance.recovery_time" and c.value == "not applicable" and not c.passed
    cc = syncgen.loads_spec(BASE)
    assert _recovery_acceptance(cc, m, 0.5) == []        # coupled_control: fault_tolerance holds the limit
