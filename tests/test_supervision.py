"""The supervisor (issue: the generated controller protects the machine when something breaks): its
properties on the CasADi function, the latched fault, flags, clear and brake in the C, the precedence of
a non-finite input, and the figures of the faults the simulation can break the gantry with."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import syncgen
from conftest import ROOT
from syncgen.check import supervision
from syncgen.check.simulate import simulate
from syncgen.spec.model import Event
from syncgen.synthesis import design
from syncgen.synthesis.supervisor import mask

SPEC = ROOT / "specs" / "gantry2_supervised.yaml"


@pytest.fixture(scope="module")
def spec():
    return syncgen.load_spec(SPEC)


@pytest.fixture(scope="module")
def d(spec):
    return design(spec, emit_c=False)


def _inputs(d, rng):
    """A random state and count-path inputs, the measured position within 0.4 x 1e-5 of the reference."""
    n, nx = d.spec.n, d.n_states
    x, started = rng.normal(0, 1, nx), np.ones(nx)
    y = rng.normal(0.25, 0.1, n)
    ref = y + rng.uniform(-0.4, 0.4, n) * 1e-5
    return x, started, np.ones(n), y, rng.normal(0, 1e-5, n), ref, rng.normal(0, 0.5, n)


def test_quiet_supervisor_leaves_the_step_exactly_as_it_is(d):
    # no flag set, every limit far: the supervised count path is step_counts bit for bit, so the
    # certificate (which linearizes step_counts) covers the loop while no fault is active
    rng = np.random.default_rng(1)
    for _ in range(50):
        x, started, en, y, dy, ref, dref = _inputs(d, rng)
        tau, xn = (np.array(v).ravel() for v in d.step_counts(x, started, en, y, dy, ref, dref))
        out = d.supervised_counts(x, started, en, y, dy, ref, dref, np.zeros(6), 0.0, np.zeros(2))
        assert np.array_equal(np.array(out[0]).ravel(), tau) and np.array_equal(np.array(out[1]).ravel(), xn)
        assert np.all(np.array(out[2]) == 0)


def test_a_following_error_trips_latches_and_brakes_with_the_law_frozen(d, spec):
    rng = np.random.default_rng(2)
    x, started, en, y, dy, ref, dref = _inputs(d, rng)
    ref = ref.copy()
    ref[1] = y[1] + 1.5 * spec.supervision.following_error[1]          # axis 1 beyond its limit
    tau, xn, flags, timer = (np.array(v).ravel() for v in
                             d.supervised_counts(x, started, en, y, dy, ref, dref, np.zeros(6), 0.0, np.zeros(2)))
    assert mask(flags, 2) & 0x1 and mask(flags, 2, axis=1) == 0x1 and mask(flags, 2, axis=0) == 0
    w = np.array(d.estimator.function(x[d.n_law_states:], y, dy)[1]).ravel()   # the velocity the law used
    brake = -np.clip(12.0 * spec.supervision.brake_rate * w, -800, 800)
    assert np.allclose(tau, brake, rtol=1e-12, atol=1e-12)
    nl = d.n_law_states
    assert np.array_equal(xn[:nl], x[:nl])                          # the law's states stay put
    # latched: back within every limit, the fault stays and so does the safe output
    ref = y.copy()
    tau2, _, flags2, _ = (np.array(v).ravel() for v in
                          d.supervised_counts(x, started, en, y, dy, ref, dref, flags, timer, np.zeros(2)))
    assert np.array_equal(flags2, flags) and np.allclose(tau2, brake)


def test_sync_error_and_encoder_jump_trip_their_own_bits(d, spec):
    rng = np.random.default_rng(3)
    x, started, en, y, dy, ref, dref = _inputs(d, rng)
    lim = spec.supervision.sync_error
    ref = y + np.array([0.6, -0.6]) * lim                            # each within its following limit
    _, _, flags, _ = d.supervised_counts(x, started, en, y, dy, ref, dref, np.zeros(6), 0.0, np.zeros(2))
    assert mask(np.array(flags), 2) == 0x2
    moved = np.array([0.0, spec.supervision.count_jump[1] + 1.0])
    _, _, flags, _ = d.supervised_counts(x, started, en, y, dy, y, dref, np.zeros(6), 0.0, moved)
    assert mask(np.array(flags), 2) == 0x4 and mask(np.array(flags), 2, axis=1) == 0x4
    _, _, flags, _ = d.supervised_counts(x, started, en, y, dy, y, dref, np.zeros(6), 0.0, moved - 1.0)
    assert mask(np.array(flags), 2) == 0                             # at the limit: plausible


def test_the_sync_effort_warning_needs_its_time_and_does_not_stop_the_machine(d, spec):
    eff = spec.supervision.sync_effort
    f = d.supervisor.function
    q = ref = np.zeros(2)
    tau = np.array([0.5 * 800, 0.0])                                 # spread 0.5 > fraction
    timer, flags = 0.0, np.zeros(6)
    steps = 0
    while not mask(flags, 2) & 0x8:
        out, _, flags, timer, active = (np.array(v).ravel() for v in f(q, ref, tau, np.zeros(2), np.zeros(2), flags, timer))
        assert active[0] == 0 and np.array_equal(out, tau)
        steps += 1
        assert steps < 10 * eff.time / spec.sample_time
    assert steps == pytest.approx(eff.time / spec.sample_time, abs=1)
    out, _, _, timer, _ = f(q, ref, np.array([0.1 * 800, 0.0]), np.zeros(2), np.zeros(2), flags, timer)
    assert float(timer) == 0.0                                       # the spread fell: the timer restarts


@pytest.fixture(scope="module")
def ctl(spec, tmp_path_factory):
    root = tmp_path_factory.mktemp("sup")
    return syncgen.load(syncgen.build(spec, root))


def _run(ctl, steps, fault_at=None, ts=1e-4):
    """A closed loop on the nominal plant (12 kg a side, 1 um counts) following the spec's sine; from
    fault_at on axis 0 produces no force. Returns statuses, torques, velocities."""
    ctl.init()
    for i in range(2):
        ctl.set_position(i, 0.0)
    q, w = np.zeros(2), np.zeros(2)
    out = []
    for k in range(steps):
        t = k * ts
        ref = 0.25 - 0.25 * np.cos(2 * np.pi * 0.4 * t) * np.ones(2)
        dref = 0.25 * 2 * np.pi * 0.4 * np.sin(2 * np.pi * 0.4 * t) * np.ones(2)
        st, tau = ctl.step_counts(np.floor(q * 1e6 + 0.5).astype(np.int64), ref, dref)
        force = tau.astype(float).copy()
        if fault_at is not None and k >= fault_at:
            force[0] = 0.0
        acc = (force - 200.0 * w) / 12.0
        q, w = q + ts * w + 0.5 * ts * ts * acc, w + ts * acc
        out.append((st, tau.copy(), w.copy(), ctl.fault_flags()))
    return out


def test_normal_operation_does_not_trip_the_c_step(ctl, spec):
    run = _run(ctl, 20000)
    assert all(st == 0 for st, *_ in run) and ctl.fault_flags() == 0


def test_the_c_step_latches_a_fault_brakes_to_rest_and_clears(ctl, spec, d):
    run = _run(ctl, 10000, fault_at=6000)
    statuses = [st for st, *_ in run]
    trip = statuses.index(3)
    assert 6000 < trip < 6000 + 20                                   # within 2 ms at 10 kHz
    assert all(s == 3 for s in statuses[trip:])                      # latched
    assert ctl.fault_flags() & 0x2                                   # the beam racked: sync error
    st = ctl.get_state()
    assert np.all(np.abs(run[-1][2]) < 0.01 * 0.63)                  # at rest 0.4 s after the trip
    # the brake: -sat(a r w) on the velocity estimate of the same step
    assert np.allclose(run[-1][1], -np.clip(12.0 * 20.0 * st["velocity"], -800, 800), rtol=1e-9, atol=1e-9)
    torques = np.array([tau for _, tau, _, _ in run[trip:]])
    assert np.all(np.abs(torques) <= 800) and np.all(np.abs(np.diff(torques[:, 1])) < 0.2 * 800)   # no jolt
    ctl.clear_fault()
    nl = d.n_law_states
    assert ctl.fault_flags() == 0 and np.all(ctl.get_state()["started"][:nl] == 0)   # the law restarts
    status, _ = ctl.step_counts(np.floor(np.zeros(2) + 0.5).astype(np.int64), np.zeros(2), np.zeros(2))
    assert status in (0, 3)                                          # runs again (3 only if a limit still trips)


def test_a_non_finite_input_is_status_1_even_under_a_fault_and_latches_nothing(ctl, spec):
    run = _run(ctl, 6100, fault_at=6000)
    assert run[-1][0] == 3
    flags = ctl.fault_flags()
    status, tau = ctl.step_counts(np.zeros(2, dtype=np.int64), np.array([np.nan, 0.0]), np.zeros(2))
    assert status == 1 and np.all(tau == 0) and ctl.fault_flags() == flags
    ctl.init()
    status, tau = ctl.step_counts(np.zeros(2, dtype=np.int64), np.array([np.inf, 0.0]), np.zeros(2))
    assert status == 1 and ctl.fault_flags() == 0                    # a bad input does not trip it


def test_fault_axis_names_the_axis(ctl, spec):
    ctl.init()
    for i in range(2):
        ctl.set_position(i, 0.0)
    ctl.step_counts(np.zeros(2, dtype=np.int64), np.zeros(2), np.zeros(2))
    status, _ = ctl.step_counts(np.array([0, 1000]), np.zeros(2), np.zeros(2))    # a 1000-count jump on axis 1
    assert status == 3 and ctl.fault_axis(1) & 0x4 and not ctl.fault_axis(0) & 0x4
    assert ctl.fault_axis(2) == 0 and ctl.fault_axis(-1) == 0


def _with(spec, *events):
    return dataclasses.replace(spec, simulation=dataclasses.replace(spec.simulation, events=tuple(events)))


@pytest.mark.parametrize("axis", [0, 1])
def test_a_lost_drive_at_speed_trips_within_2_ms_near_the_sync_limit_and_brakes_to_rest(spec, axis, figure):
    s = _with(spec, Event(1.875, axis, fault="drive_lost"))
    f = supervision.figures(s, simulate(design(s)).summary)
    assert f.delay is not None and 0 <= f.delay <= 2e-3, f
    assert f.sync_at_trip <= 1.1 * spec.supervision.sync_error, f
    assert f.to_rest is not None and f.to_rest <= 0.5, f
    figure(f"drive {spec.axes[axis].name} lost at 0.63 m/s: trip after {f.delay * 1e3:.2f} ms, sync error "
           f"{f.sync_at_trip * 1e6:.2f} um (limit {spec.supervision.sync_error * 1e6:g}), at rest {f.to_rest:.3f} s later")


def test_a_frozen_encoder_at_speed_trips_within_5_ms(spec, figure):
    s = _with(spec, Event(1.875, 1, fault="encoder_frozen"))
    f = supervision.figures(s, simulate(design(s)).summary)
    assert f.delay is not None and 0 <= f.delay <= 5e-3, f
    # without the racking limit, the following-error limit alone catches it within 5 ms too
    alone = dataclasses.replace(s, supervision=dataclasses.replace(s.supervision, sync_error=None))
    g = supervision.figures(alone, simulate(design(alone)).summary)
    assert g.delay is not None and 0 <= g.delay <= 5e-3 and g.trip_flags == 0x1, g
    figure(f"encoder frozen at speed: trip after {f.delay * 1e3:.2f} ms on {supervision.flag_names(f.trip_flags)}; "
           f"on the following error alone after {g.delay * 1e3:.2f} ms")


def test_a_binding_rail_raises_the_sync_effort_warning_before_any_following_error_trip(spec, figure):
    s = _with(spec, Event(0.2, 0, fault="binding", torque=300.0))
    r = simulate(design(s))
    f = supervision.figures(s, r.summary)
    assert f.effort_warning is not None
    if f.trip_time is not None:
        assert f.effort_warning < f.trip_time
    # the following-error limit: not reached before the warning
    e = np.abs(r.trace.e)[r.trace.t <= f.effort_warning]
    assert np.all(e < np.array(spec.supervision.following_error)), e.max()
    figure(f"binding rail (+300 N/s of friction from 0.2 s): sync-effort warning at {f.effort_warning:.3f} s, "
           f"peak |e| before it {e.max() * 1e6:.1f} um (limit {spec.supervision.following_error[0] * 1e3:g} mm)")


def test_verify_judges_a_fault_run_and_fails_a_late_trip(spec):
    s = _with(spec, Event(1.875, 0, fault="drive_lost"))
    checks = {c.name: c for c in syncgen.verify(s).checks}
    assert checks["supervision.trip_time"].passed and checks["supervision.rest_time"].passed
    slow = dataclasses.replace(s, acceptance=dataclasses.replace(s.acceptance, trip_time_max=1e-4))
    checks = {c.name: c for c in syncgen.verify(slow).checks}
    assert not checks["supervision.trip_time"].passed


def _variant(path, supervision_text, **replace):
    """A spec of specs/ with a supervision section added (the YAML appended), and fields replaced."""
    text = (ROOT / "specs" / path).read_text() + supervision_text
    s = syncgen.loads_spec(text)
    return dataclasses.replace(s, **replace) if replace else s


VARIANTS = {
    # float, counts: the supervisor's comparisons and timer in float, no double promotion
    "float_counts": lambda: _variant("gantry2_supervised.yaml", "", real="float"),
    # a task mode: following error on the task coordinates, the safe output outside the domain too
    "task": lambda: _variant("gantry2_task.yaml", "supervision: {following_error: 1.0, action: zero_torque}\n"),
    # coupled control on q and dq (no sensors), brake on the measured velocity
    "coupled_control": lambda: _variant("paper4_coupled_control.yaml",
                                        "supervision: {following_error: 5.0, sync_error: 4.0, brake_rate: 50}\n"),
}


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_supervised_builds_compile_clean_and_match_their_casadi_function(name):
    spec = VARIANTS[name]()
    checks = {c.name: c for c in syncgen.verify(spec).checks}
    for key, c in checks.items():
        if key.startswith(("compile.", "equivalence.")):
            assert c.passed, c
    assert checks["supervision.no_false_trip"].passed, checks["supervision.no_false_trip"]


def test_a_jam_trips_the_supervisor(spec):
    s = _with(spec, Event(1.875, 0, fault="jam", torque=2000.0))
    f = supervision.figures(s, simulate(design(s)).summary)
    assert f.delay is not None and 0 <= f.delay <= spec.acceptance.trip_time_max, f
    assert f.to_rest is not None and f.to_rest <= spec.acceptance.rest_time_max, f


def test_the_equivalence_checks_cover_quiet_and_tripped_steps(spec, tmp_path, monkeypatch):
    # the random draws must exercise both outcomes, or the check would compare only one branch
    from syncgen.check import equivalence
    seen = []
    real_ok = equivalence._ok
    monkeypatch.setattr(equivalence, "_ok", lambda d_, status: seen.append(status) or real_ok(d_, status))
    d_c = design(spec)
    checks = equivalence.equivalence(d_c, syncgen.build(spec, tmp_path))
    assert all(c.passed for c in checks), checks
    n = equivalence.EQUIVALENCE_SAMPLES
    for draws in (seen[:n], seen[n:2 * n]):                           # step, then step_counts
        assert draws.count(0) >= n // 4 and draws.count(3) >= n // 4, (draws.count(0), draws.count(3))


def test_a_run_the_supervisor_stopped_leaves_the_tracking_figures_unjudged(spec):
    # after a drive loss the braked machine cannot track: the last second's errors are not the design's
    s = _with(spec, Event(1.875, 0, fault="drive_lost"))
    report = syncgen.verify(s)
    checks = {c.name: c for c in report.checks}
    assert checks["acceptance.steady_state_error"].value == "not judged"
    assert checks["acceptance.sync_error"].value == "not judged"
    assert all(c.passed for c in report.checks), [c for c in report.checks if not c.passed]


def test_a_damping_brake_creeps_under_a_constant_load_and_verify_says_so(spec):
    # the brake is -sat(a r w): a constant load F leaves the axes creeping at F / (a r), not at rest
    from syncgen.spec.model import StepDisturbance
    load = dataclasses.replace(spec.simulation.plant, inertia_scale=(1.13908, 1.04216), viscous=(182.973, 228.843),
                               coulomb=(13.0319, 14.535), load=(-14.6383, -3.87548),
                               step_disturbance=StepDisturbance(1.0, (-11.8618, -9.50747)))   # a sweep draw
    s = _with(dataclasses.replace(spec, simulation=dataclasses.replace(spec.simulation, plant=load)),
              Event(1.875, 0, fault="drive_lost"))
    checks = {c.name: c for c in syncgen.verify(s).checks}
    assert not checks["supervision.rest_time"].passed and checks["supervision.rest_time"].value == "not at rest"
    r = simulate(design(s))
    assert np.all(np.abs(r.trace.dq[-1]) > 0.01 * 0.63), r.trace.dq[-1]      # creeping at ~0.02 m/s
