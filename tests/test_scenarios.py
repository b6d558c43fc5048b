"""The paper's scenarios and the examples, in the compiled validation simulation."""

import numpy as np
import pytest

import syncgen

from conftest import ROOT, SPECS


@pytest.mark.parametrize("spec_path", SPECS, ids=lambda p: p.stem)
def test_every_example_passes_verify(spec_path):
    report = syncgen.verify(syncgen.load_spec(spec_path))
    failed = [c for c in report.checks if not c.passed]
    assert not failed, report.text()
    names = {c.name for c in report.checks}
    assert {"compile.strict_c99", "equivalence.random_inputs", "equivalence.trajectory",
            "simulation.finite", "stability.spectral_radius.nominal"} <= names


def _sim(name, edit=lambda s: s):
    text = (ROOT / "specs" / f"{name}.yaml").read_text()
    return syncgen.simulate(syncgen.loads_spec(edit(text), source=f"{name}.yaml"))


def test_paper_scenarios_converge():
    for name in ("paper4_tracking", "paper4_sync", "paper4_coupled_control"):     # ideal sensors
        m = _sim(name).metrics
        for a in m.axes:
            assert a.steady_state_error < 1e-6, (name, a)
        assert m.sync_error < 1e-6


def test_the_rig_on_its_encoder_ends_within_one_count():
    # paper4_coupled_error reads the rig's encoder (one count 2 pi / 88064 rad) through the observer
    count = 2 * np.pi / (2048 * 43)
    for name in ("paper4_coupled_error", "paper4_finite_time"):
        r = _sim(name)
        for a in r.metrics.axes:
            assert a.steady_state_error <= count, (name, a)
        limit = 0.05 * 1.2                              # ripple within 5% of the rig's 1.2 N m
        assert max(r.summary["tau_ripple_pp"]) <= limit, (name, r.summary["tau_ripple_pp"])


def test_coupled_control_keeps_every_axis_tracking_after_losing_axis_0():
    r = _sim("paper4_coupled_control")
    t, e = r.trace.t, r.trace.e
    after = t > 2.51
    assert np.max(np.abs(e[after])) < 1e-2            # the bump stays small
    assert np.max(np.abs(e[t > 4.0])) < 1e-5           # and every axis is back on its reference
    assert np.max(np.abs(r.trace.tau[t > 2.6, 0])) > 1e-3   # axis 0 is driven (by the sync loop alone)


def test_redundancy_is_what_coupled_control_adds():
    """With a moving (sine) reference a lost axis stops tracking in tracking mode, but keeps tracking
    in coupled control, where the sync loop drives it."""
    sine = lambda s: s.replace("reference: {type: constant, value: [1, 2, 3, 4]}",
                               "reference: {type: sine, amplitude: [1, 2, 3, 4], frequency: 0.1}").replace(
                               "settling_time_max: 1.5, ", "")   # no settling time with a sine reference
    lose = lambda s: sine(s).replace("  reference:", "  events: [{at: 2.51, axis: 0, tracking: lost}]\n  reference:", 1)
    coupled = _sim("paper4_coupled_control", sine)
    tracking = _sim("paper4_tracking", lose)
    late = coupled.trace.t > 4.0
    assert np.max(np.abs(coupled.trace.e[late, 0])) < 1e-4
    assert np.max(np.abs(tracking.trace.e[late, 0])) > 1e-1
    assert np.max(np.abs(tracking.trace.e[late, 1:])) < 1e-4     # the others do not notice


def _spread(r):
    t, e = r.trace.t, r.trace.e
    spread = e.max(axis=1) - e.min(axis=1)
    settling = [a.settling_time for a in r.metrics.axes]
    return float(np.sum(spread) * (t[1] - t[0])), max(settling) - min(settling)


def test_synchronization_reduces_the_spread_of_the_errors_where_C_matters():
    """Paper's C / 50 (so C, not K, sets the settling time): without synchronization the axes
    settle over a 1.2 s spread; the sync loop makes them converge together."""
    iae_t, settle_t = _spread(_sim("paper4_slow_tracking"))
    iae_s, settle_s = _spread(_sim("paper4_slow_sync"))
    iae_c, settle_c = _spread(_sim("paper4_slow_coupled_control"))
    assert settle_t > 1.0
    assert iae_s < 0.5 * iae_t and settle_s < 0.4 * settle_t
    assert iae_c < 0.5 * iae_t and settle_c < 0.4 * settle_t


def test_with_the_papers_gains_sync_changes_little():
    """With C >> K every axis settles in about 0.6 s either way (the paper's Table 4 does not follow
    from its Table 3 gains): the README says so; this keeps it true."""
    for name in ("paper4_tracking", "paper4_coupled_error"):
        settling = [a.settling_time for a in _sim(name).metrics.axes]
        assert 0.5 < min(settling) and max(settling) < 0.7, (name, settling)


def test_float_build_with_encoder_and_filtered_velocity_reaches_encoder_resolution():
    m = _sim("paper4_finite_time").metrics
    count = 1 / 14016
    for a in m.axes:
        assert a.steady_state_error < 3 * count
