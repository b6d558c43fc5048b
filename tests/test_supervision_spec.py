"""The top-level `supervision` section, the fault events of `simulation.events` and the supervisor's
acceptance limits: their forms, defaults and boundaries, as the loader reads them (the refusals, one
per message, are in tests/bad_specs/supervision_*.yaml and events_*.yaml)."""

from __future__ import annotations

import copy
import dataclasses

import pytest

import syncgen
from syncgen.emit.identity import meaning_sha256
from syncgen.errors import SpecError
from syncgen.spec import schema_problem
from syncgen.spec.model import (BRAKE_RATE, FAULTS, REST_TIME_MAX, SUPERVISION_ACTIONS, TRIP_TIME_MAX, Event, Spec,
                                Supervision, SyncEffort)
from syncgen.spec.yamlload import load_yaml

from test_bad_specs import BASE

SENSORS = "sensors: {counts_per_unit: 14016, estimator: {type: difference, bandwidth: 2000}}\n"
LIMITED = BASE.replace("inertia: 1.0e-3}", "inertia: 1.0e-3, torque_limit: 5}")

TASK = """\
syncgen: 1
name: arm2
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 2.0e-3, torque_limit: 5}
  - {name: q2, inertia: 1.0e-3, torque_limit: 5}
disturbance_observer: {gain: 2000}
coupling: {mode: task_sync, matrix: common_difference}
task:
  h: ["l1*cos(q1) + l2*cos(q1 + q2)", "l1*sin(q1) + l2*sin(q1 + q2)"]
  constants: {l1: 0.3, l2: 0.25}
  domain: {q1: [-1.5, 1.5], q2: [0.2, 2.8]}
control:
  C: [60, 60]
  law: {type: linear, K: 20}
  observer_gain: 2000
"""


def with_supervision(body: str, base: str = BASE, extra: str = "") -> str:
    """`base` with `extra` (a sensors section, say) and `supervision: {body}` before its simulation."""
    return base.replace("simulation:\n", f"{extra}supervision: {{{body}}}\nsimulation:\n", 1)


def with_events(events: str, base: str = BASE, extra: str = "") -> str:
    text = base.replace("  duration: 1\n", f"  duration: 1\n  events: [{events}]\n", 1)
    return text.replace("simulation:\n", f"{extra}simulation:\n", 1)


def loads(text: str) -> Spec:
    return syncgen.loads_spec(text)


def refused(text: str) -> SpecError:
    with pytest.raises(SpecError) as err:
        loads(text)
    return err.value


# --- the model --------------------------------------------------------------------------------------

def test_the_model():
    assert [f.name for f in dataclasses.fields(Supervision)] == [
        "following_error", "sync_error", "count_jump", "action", "brake_rate", "sync_effort"]
    assert [f.name for f in dataclasses.fields(SyncEffort)] == ["fraction", "time"]
    assert [f.name for f in dataclasses.fields(Event)] == ["at", "axis", "tracking", "fault", "torque"]
    names = [f.name for f in dataclasses.fields(Spec)]
    assert names.index("supervision") == names.index("sensors") + 1
    assert SUPERVISION_ACTIONS == ("brake", "zero_torque") and BRAKE_RATE == 20.0
    assert FAULTS == ("drive_lost", "encoder_frozen", "jam", "binding")
    assert (TRIP_TIME_MAX, REST_TIME_MAX) == (0.005, 0.5)


# --- the section ------------------------------------------------------------------------------------

def test_no_section_and_a_null_section_are_no_supervision():
    assert loads(BASE).supervision is None
    assert loads(BASE.replace("simulation:\n", "supervision: ~\nsimulation:\n")).supervision is None


def test_defaults():
    s = loads(with_supervision("following_error: 0.002")).supervision
    assert s == Supervision(following_error=(0.002,) * 4, sync_error=None, count_jump=None, action="brake",
                            brake_rate=BRAKE_RATE, sync_effort=None)


def test_nulls_are_the_defaults():
    s = loads(with_supervision("following_error: 0.002, sync_error: ~, count_jump: ~, action: ~, brake_rate: ~, "
                               "sync_effort: ~")).supervision
    assert s == loads(with_supervision("following_error: 0.002")).supervision


def test_every_key():
    s = loads(with_supervision("following_error: [0.001, 0.002, 0.003, 0.004], sync_error: 0.0005, "
                               "count_jump: [400, 500, 600, 700], action: brake, brake_rate: 50, "
                               "sync_effort: {fraction: 0.3, time: 0.5}", LIMITED, SENSORS)).supervision
    assert s.following_error == (0.001, 0.002, 0.003, 0.004)
    assert s.sync_error == 0.0005
    assert s.count_jump == (400, 500, 600, 700) and all(type(c) is int for c in s.count_jump)
    assert s.action == "brake" and s.brake_rate == 50.0
    assert s.sync_effort == SyncEffort(0.3, 0.5)


@pytest.mark.parametrize("body", ["following_error: 0.002", "sync_error: 0.0005", "count_jump: 400"])
def test_any_one_limit_is_enough(body):
    s = loads(with_supervision(body, extra=SENSORS)).supervision
    assert [k for k in ("following_error", "sync_error", "count_jump") if getattr(s, k) is not None] == \
        [body.split(":")[0]]


def test_count_jump_is_a_whole_number_broadcast_to_every_axis():
    s = loads(with_supervision("count_jump: 400.0", extra=SENSORS)).supervision
    assert s.count_jump == (400,) * 4 and all(type(c) is int for c in s.count_jump)
    assert s.following_error is None and s.sync_error is None


@pytest.mark.parametrize("bits, jump, ok", [(16, 32767, True), (16, 32768, False),
                                            (32, 2 ** 31 - 1, True), (32, 2 ** 31, False)])
def test_count_jump_is_below_half_the_counter(bits, jump, ok):
    extra = SENSORS.replace("estimator", f"counter_bits: {bits}, estimator")
    text = with_supervision(f"count_jump: {jump}", extra=extra)
    if ok:
        assert loads(text).supervision.count_jump == (jump,) * 4
    else:
        err = refused(text)
        assert err.path == "supervision.count_jump" and f"2^{bits - 1} = {2 ** (bits - 1)} counts" in err.message


def test_zero_torque_has_no_brake():
    s = loads(with_supervision("following_error: 0.002, action: zero_torque")).supervision
    assert s.action == "zero_torque" and s.brake_rate == 0.0
    err = refused(with_supervision("following_error: 0.002, action: zero_torque, brake_rate: 20"))
    assert err.path == "supervision.brake_rate" and "no brake with action zero_torque" in err.message


@pytest.mark.parametrize("rate, ok", [(5000, True), (5001, False)])      # brake_rate x 1e-4 <= 0.5
def test_the_brake_rates_boundary_against_the_sample_time(rate, ok):
    text = with_supervision(f"following_error: 0.002, brake_rate: {rate}")
    if ok:
        assert loads(text).supervision.brake_rate == rate
    else:
        assert refused(text).path == "supervision.brake_rate"


@pytest.mark.parametrize("rate, ok", [(100, True), (101, False)])        # min bandwidth 400 / 4
def test_the_brake_rates_boundary_against_the_estimator(rate, ok):
    extra = SENSORS.replace("bandwidth: 2000", "bandwidth: [2000, 400, 2000, 800]")
    text = with_supervision(f"following_error: 0.002, brake_rate: {rate}", extra=extra)
    if ok:
        assert loads(text).supervision.brake_rate == rate
    else:
        err = refused(text)
        assert err.path == "supervision.brake_rate" and "estimated velocity" in err.message


def test_the_default_brake_rate_is_checked_too_but_not_with_zero_torque():
    extra = SENSORS.replace("bandwidth: 2000", "bandwidth: 40")
    err = refused(with_supervision("following_error: 0.002", extra=extra))
    assert err.path == "supervision.brake_rate" and "the default brake_rate (20 1/s)" in err.message
    assert loads(with_supervision("following_error: 0.002, brake_rate: 10", extra=extra)).supervision.brake_rate == 10
    zero = with_supervision("following_error: 0.002, action: zero_torque", extra=extra)
    assert loads(zero).supervision.brake_rate == 0


@pytest.mark.parametrize("effort, ok", [("{fraction: 1.999, time: 1.0e-4}", True), ("{fraction: 2, time: 0.5}", False),
                                        ("{fraction: 0.3, time: 0.9e-4}", False), ("{fraction: 0.3, time: 100}", True)])
def test_sync_effort_boundaries(effort, ok):
    text = with_supervision(f"following_error: 0.002, sync_effort: {effort}", LIMITED)
    if ok:
        assert loads(text).supervision.sync_effort is not None     # beyond the simulation's duration is fine
    else:
        assert refused(text).path.startswith("supervision.sync_effort.")


def test_sync_effort_needs_every_torque_limit():
    err = refused(with_supervision("following_error: 0.002, sync_effort: {fraction: 0.3, time: 0.5}"))
    assert err.path == "supervision.sync_effort" and "axis q1 has no torque_limit" in err.message


def test_the_task_modes_take_following_error_per_coordinate_but_no_sync_error():
    s = loads(TASK + "supervision: {following_error: [0.001, 0.002], sync_effort: {fraction: 0.5, time: 0.01}}\n")
    assert s.supervision.following_error == (0.001, 0.002) and s.supervision.sync_effort == SyncEffort(0.5, 0.01)
    err = refused(TASK + "supervision: {following_error: 0.001, sync_error: 0.001}\n")
    assert err.path == "supervision.sync_error" and "use following_error" in err.message


def test_the_supervision_changes_the_controller_and_its_acceptance_limits_do_not():
    base = loads(BASE)
    one = loads(with_supervision("following_error: 0.002"))
    assert meaning_sha256(one) != meaning_sha256(base)
    for change in ("following_error: 0.003", "following_error: 0.002, action: zero_torque",
                   "following_error: 0.002, brake_rate: 30", "following_error: 0.002, sync_error: 0.001"):
        assert meaning_sha256(loads(with_supervision(change))) != meaning_sha256(one), change
    limits = with_supervision("following_error: 0.002").replace(
        "acceptance: {settling_time_max: 1.5}", "acceptance: {settling_time_max: 1.5, trip_time_max: 0.01, "
        "rest_time_max: 1}")
    assert meaning_sha256(loads(limits)) == meaning_sha256(one)


# --- the acceptance limits of the supervisor --------------------------------------------------------

def test_the_trip_and_rest_limits_have_defaults():
    for text in (BASE, with_supervision("following_error: 0.002")):
        acc = loads(text).acceptance
        assert acc.trip_time_max == TRIP_TIME_MAX and acc.rest_time_max == REST_TIME_MAX


def test_the_trip_and_rest_limits_are_read_with_a_supervision_section():
    text = with_supervision("following_error: 0.002").replace(
        "acceptance: {settling_time_max: 1.5}", "acceptance: {trip_time_max: 0.002, rest_time_max: 0.25}")
    acc = loads(text).acceptance
    assert acc.trip_time_max == 0.002 and acc.rest_time_max == 0.25
    for key in ("trip_time_max", "rest_time_max"):
        err = refused(BASE.replace("acceptance: {settling_time_max: 1.5}", f"acceptance: {{{key}: 0.1}}"))
        assert err.path == f"acceptance.{key}" and "judged only with a supervision section" in err.message
        null = BASE.replace("acceptance: {settling_time_max: 1.5}", f"acceptance: {{{key}: ~}}")
        assert getattr(loads(null).acceptance, key) in (TRIP_TIME_MAX, REST_TIME_MAX)


# --- fault events -----------------------------------------------------------------------------------

def test_tracking_events_are_as_before():
    events = loads(with_events("{at: 0.5, axis: 1, tracking: lost}, {at: 0.7, axis: 1, tracking: restored}"))
    assert events.simulation.events == (Event(0.5, 1, "lost"), Event(0.7, 1, "restored"))
    assert all(ev.fault is None and ev.torque == 0.0 for ev in events.simulation.events)


def test_fault_events_sorted_with_the_tracking_events():
    spec = loads(with_events("{at: 0.9, axis: 3, fault: binding, torque: 0.5}, {at: 0.1, axis: 0, fault: jam, "
                             "torque: -0.2}, {at: 0.5, axis: 1, tracking: lost}, {at: 0.3, axis: 2, "
                             "fault: drive_lost}, {at: 0.4, axis: 2, fault: encoder_frozen}", extra=SENSORS))
    assert spec.simulation.events == (
        Event(0.1, 0, fault="jam", torque=-0.2), Event(0.3, 2, fault="drive_lost"),
        Event(0.4, 2, fault="encoder_frozen"), Event(0.5, 1, tracking="lost"),
        Event(0.9, 3, fault="binding", torque=0.5))


def test_a_null_tracking_or_fault_or_torque_is_absent():
    spec = loads(with_events("{at: 0.5, axis: 1, tracking: ~, fault: jam, torque: 0.1}, "
                             "{at: 0.6, axis: 1, tracking: lost, fault: ~, torque: ~}"))
    assert spec.simulation.events == (Event(0.5, 1, fault="jam", torque=0.1), Event(0.6, 1, tracking="lost"))


@pytest.mark.parametrize("event, path, text", [
    ("{at: 0.5, axis: 1, tracking: lost, fault: jam}", "simulation.events[0]",
     "needs exactly one of tracking or fault"),
    ("{at: 0.5, axis: 1}", "simulation.events[0].tracking", "needs exactly one of tracking or fault"),
    ("{at: 0.5, axis: 1, fault: jam}", "simulation.events[0].torque", "is required for fault jam"),
    ("{at: 0.5, axis: 1, fault: binding, torque: 0}", "simulation.events[0].torque", "must be nonzero"),
    ("{at: 0.5, axis: 1, fault: drive_lost, torque: 1}", "simulation.events[0].torque", "not to drive_lost"),
    ("{at: 0.5, axis: 1, fault: encoder_frozen}", "simulation.events[0].fault", "no sensors section"),
])
def test_fault_events_are_checked(event, path, text):
    err = refused(with_events(event))
    assert err.path == path and text in err.message


def test_peak_and_recovery_limits_look_at_tracking_events_only():
    acc = "acceptance: {settling_time_max: 1.5}"
    faults = with_events("{at: 0.5, axis: 1, fault: drive_lost}")
    for key in ("peak_error_max", "recovery_time_max"):
        err = refused(faults.replace(acc, f"acceptance: {{{key}: 0.1}}"))
        assert err.path == f"acceptance.{key}" and "holds no tracking event" in err.message
        both = with_events("{at: 0.2, axis: 1, fault: drive_lost}, {at: 0.5, axis: 2, tracking: lost}")
        assert getattr(loads(both.replace(acc, f"acceptance: {{{key}: 0.1}}")).acceptance, key) == 0.1


# --- the published schema ---------------------------------------------------------------------------

def test_the_section_and_the_events_are_in_the_schema():
    text = with_events("{at: 0.2, axis: 1, fault: jam, torque: 0.1}, {at: 0.5, axis: 2, tracking: lost}",
                       with_supervision("following_error: 0.002, sync_error: 0.001, count_jump: [1, 2, 3, 4], "
                                        "action: brake, brake_rate: 20, sync_effort: {fraction: 0.3, time: 0.5}",
                                        LIMITED, SENSORS))
    text = text.replace("acceptance: {settling_time_max: 1.5}", "acceptance: {trip_time_max: 0.01, rest_time_max: 1}")
    loads(text)
    tree = load_yaml(text.encode())[0]
    assert schema_problem(tree) is None
    for change, path in (
            (lambda t: t["supervision"].update(action="coast"), "supervision.action"),
            (lambda t: t["supervision"].update(count_jump=0), "supervision.count_jump"),
            (lambda t: t["supervision"].update(brake_rat=1), "supervision"),
            (lambda t: t["supervision"]["sync_effort"].update(fraction=2), "supervision.sync_effort.fraction"),
            (lambda t: t["supervision"].pop("sync_effort"), None),
            (lambda t: t.update(supervision={"action": "brake"}), "supervision"),
            (lambda t: t["simulation"]["events"][0].update(tracking="lost"), "simulation.events[0]"),
            (lambda t: t["simulation"]["events"][1].pop("tracking"), "simulation.events[1]"),
            (lambda t: t["simulation"]["events"][0].update(fault="stall"), "simulation.events[0].fault"),
            (lambda t: t["simulation"]["events"][0].update(torque=0), "simulation.events[0].torque"),
            (lambda t: t["acceptance"].update(trip_time_max=0), "acceptance.trip_time_max")):
        bad = copy.deepcopy(tree)
        change(bad)
        problem = schema_problem(bad)
        assert (problem and problem[0]) == path, (path, problem)
