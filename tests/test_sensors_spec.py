"""The top-level `sensors` section: its forms (counts per motor revolution and gear, or counts per
unit), scalars and per-axis lists, defaults, the acceptance limits that need it, and the controller's
identity (the meaning hash), which the sensors change and the acceptance limits do not."""

from __future__ import annotations

import math

import pytest

from syncgen.emit.identity import meaning_sha256
from syncgen.errors import SpecError
from syncgen.spec import loads
from syncgen.spec.model import RIPPLE_MAX, SATURATION_MAX
from syncgen.spec.sensors import default_velocity_error

from test_bad_specs import BASE

EST = "estimator: {type: difference, bandwidth: 2000}"


def with_sensors(body: str, base: str = BASE) -> str:
    return base.replace("simulation:\n", f"sensors: {{{body}}}\nsimulation:\n", 1)


def test_counts_per_rev_and_gear_give_counts_per_rad():
    spec = loads(with_sensors(f"counts_per_rev: 2048, gear: 43, {EST}"))
    assert spec.sensors.counts_per_unit == pytest.approx((2048 * 43 / (2 * math.pi),) * 4)
    assert spec.sensors.counts_per_unit[0] == pytest.approx(14015.82, abs=0.01)
    assert spec.sensors.count(2) == pytest.approx(2 * math.pi / (2048 * 43))


def test_the_gear_defaults_to_one():
    spec = loads(with_sensors(f"counts_per_rev: 2048, {EST}"))
    assert spec.sensors.counts_per_unit == pytest.approx((2048 / (2 * math.pi),) * 4)


def test_defaults():
    spec = loads(with_sensors(f"counts_per_unit: 14016, {EST}"))
    s = spec.sensors
    assert s.counts_per_unit == (14016.0,) * 4
    assert s.counter_bits == (32,) * 4 and s.direction == (1,) * 4
    assert s.estimator == "difference" and s.bandwidth == (2000.0,) * 4
    assert all(isinstance(b, int) for b in s.counter_bits + s.direction)


def test_per_axis_lists():
    spec = loads(with_sensors("counts_per_rev: [2048, 4096, 1024, 2048], gear: [43, 1, 10, 43], "
                              "counter_bits: [16, 32, 16, 32], direction: [1, -1, -1, 1], "
                              "estimator: {type: pll, bandwidth: [400, 800, 1200, 1600]}"))
    s = spec.sensors
    assert s.counts_per_unit == pytest.approx(tuple(c * g / (2 * math.pi) for c, g in
                                                    zip((2048, 4096, 1024, 2048), (43, 1, 10, 43))))
    assert s.counter_bits == (16, 32, 16, 32) and s.direction == (1, -1, -1, 1)
    assert s.estimator == "pll" and s.bandwidth == (400.0, 800.0, 1200.0, 1600.0)


def test_counts_per_unit_on_a_linear_axis():
    base = BASE.replace("{name: q2, inertia: 1.0e-3}", "{name: q2, inertia: 1.0e-3, motion: linear}")
    spec = loads(with_sensors(f"counts_per_unit: [14016, 2.0e+5, 14016, 14016], {EST}", base))
    assert spec.sensors.count(1) == pytest.approx(5e-6)
    with pytest.raises(SpecError) as err:
        loads(with_sensors(f"counts_per_rev: 2048, {EST}", base))
    assert err.value.path == "sensors.counts_per_rev" and "axis q2 is linear" in err.value.message


def test_no_section_and_a_null_section_are_no_sensors():
    assert loads(BASE).sensors is None
    assert loads(BASE.replace("simulation:\n", "sensors: ~\nsimulation:\n")).sensors is None


@pytest.mark.parametrize("estimator, bandwidth, ok", [
    ("pll", 4999, True), ("pll", 5000, False),                  # Ts kp < 1: bandwidth < 1 / (2 Ts) = 5000
    ("observer", 5000, True), ("observer", 5001, False),        # bandwidth Ts <= 0.5
    ("difference", 5000, True), ("difference", 5001, False),
])
def test_the_bandwidths_boundary(estimator, bandwidth, ok):
    text = with_sensors(f"counts_per_unit: 14016, estimator: {{type: {estimator}, bandwidth: {bandwidth}}}")
    if ok:
        assert loads(text).sensors.bandwidth == (float(bandwidth),) * 4
    else:
        with pytest.raises(SpecError) as err:
            loads(text)
        assert err.value.path == "sensors.estimator.bandwidth" and "5000 rad/s" in err.value.message


def test_the_observer_estimator_with_a_disturbance_observer_is_allowed():
    spec = loads(with_sensors("counts_per_unit: 14016, estimator: {type: observer, bandwidth: 400}"))
    assert spec.dob_gain is not None and spec.sensors.estimator == "observer"


def test_the_settling_band_uses_each_axis_count():
    text = BASE.replace("value: [1, 2, 3, 4]", "value: [1, 0.001, 3, 4]")
    assert loads(with_sensors(f"counts_per_unit: [14016, 1.0e+5, 14016, 14016], {EST}", text))
    with pytest.raises(SpecError) as err:
        loads(with_sensors(f"counts_per_unit: 14016, {EST}", text))
    assert err.value.path == "acceptance.settling_time_max" and "one encoder count" in err.value.message


def test_acceptance_limits():
    base = BASE.replace("{name: q1, inertia: 1.0e-3}", "{name: q1, inertia: 1.0e-3, torque_limit: 5}")
    plain = loads(base).acceptance
    assert (plain.torque_ripple_max, plain.saturation_max, plain.velocity_error_max) == (RIPPLE_MAX, SATURATION_MAX,
                                                                                         None)
    text = with_sensors(f"counts_per_unit: 14016, {EST}", base).replace(
        "acceptance: {settling_time_max: 1.5}",
        "acceptance: {settling_time_max: 1.5, torque_ripple_max: 0.2, saturation_max: 0, velocity_error_max: 0.3}")
    acc = loads(text).acceptance
    assert (acc.torque_ripple_max, acc.saturation_max, acc.velocity_error_max) == (0.2, 0.0, 0.3)


def test_the_default_velocity_error_is_a_backward_differences_quantization():
    spec = loads(with_sensors(f"counts_per_unit: 14016, {EST}"))
    expected = (1 / 14016) / (1.0e-4 * math.sqrt(6))
    assert default_velocity_error(spec.sensors, spec.sample_time, 0) == pytest.approx(expected)


def test_the_meaning_hash_counts_the_sensors_but_not_the_acceptance():
    base = BASE.replace("{name: q1, inertia: 1.0e-3}", "{name: q1, inertia: 1.0e-3, torque_limit: 5}")
    none = meaning_sha256(loads(base))
    one = meaning_sha256(loads(with_sensors(f"counts_per_unit: 14016, {EST}", base)))
    assert one != none
    for change in ("counts_per_unit: 14017, " + EST, f"counts_per_unit: 14016, counter_bits: 16, {EST}",
                   f"counts_per_unit: 14016, direction: -1, {EST}",
                   "counts_per_unit: 14016, estimator: {type: difference, bandwidth: 2001}",
                   "counts_per_unit: 14016, estimator: {type: pll, bandwidth: 2000}"):
        assert meaning_sha256(loads(with_sensors(change, base))) != one, change
    limits = with_sensors(f"counts_per_unit: 14016, {EST}", base).replace(
        "acceptance: {settling_time_max: 1.5}", "acceptance: {settling_time_max: 1.5, torque_ripple_max: 0.5, "
        "saturation_max: 0.2, velocity_error_max: 1}")
    assert meaning_sha256(loads(limits)) == one
