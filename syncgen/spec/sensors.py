"""The top-level `sensors` section of spec format v1: the encoder counter each axis's position is read
from (counts per unit, counter width, direction) and the estimator that turns its counts into the
velocity the law uses, with the checks that the discrete estimator is close to its continuous design.
loader.py calls `read_sensors`; the meaning of every key is in docs/spec.md, the estimators' equations
in syncgen/synthesis/estimator.py and docs/derivation.md.
"""

from __future__ import annotations

import math

from .model import COUNTER_BITS, ESTIMATORS, Axis, Sensors
from .reader import PARAM_RANGE, Ctx, Map, choice, number, vector

KEYS = ("counts_per_rev", "gear", "counts_per_unit", "counter_bits", "direction", "estimator")
DIRECTIONS = (1, -1)
POLE_MAX = 0.5        # observer, difference: bandwidth x sample_time at most this (the pole exp(-bw Ts))


def read_sensors(ctx: Ctx, value, axes: tuple[Axis, ...], sample_time: float) -> Sensors:
    """The checked `sensors` section, counts resolved to counts per unit of each axis."""
    m = Map(ctx, value, "sensors", KEYS)
    n = len(axes)
    counts = _read_counts(ctx, m, axes)
    bits = _whole_choice(ctx, m.get("counter_bits", 32), "sensors.counter_bits", n, COUNTER_BITS)
    direction = _whole_choice(ctx, m.get("direction", 1), "sensors.direction", n, DIRECTIONS)
    kind, bandwidth = _read_estimator(ctx, m.required("estimator"), n, sample_time)
    return Sensors(counts, bits, direction, kind, bandwidth)


def _entry(base: str, value, k: int) -> str:
    """The path of axis k's entry of a per-axis key: the key itself when it is a scalar."""
    return f"{base}[{k}]" if isinstance(value, list) else base


def _read_counts(ctx: Ctx, m: Map, axes: tuple[Axis, ...]) -> tuple[float, ...]:
    """counts_per_unit, given as it is or as counts_per_rev x gear / (2 pi) on rotary axes."""
    n = len(axes)
    if m.has("counts_per_rev") and m.has("counts_per_unit"):
        raise ctx.error("sensors.counts_per_unit", "give one of counts_per_rev (with gear) and counts_per_unit, "
                        "not both")
    if not m.has("counts_per_rev") and not m.has("counts_per_unit"):
        raise ctx.error("sensors", "needs counts_per_rev (rotary axes) or counts_per_unit")
    if m.has("gear") and not m.has("counts_per_rev"):
        raise ctx.error("sensors.gear", "applies only with counts_per_rev (counts_per_unit already counts "
                        "after the gear)")
    if m.has("counts_per_unit"):
        return vector(ctx, m.get("counts_per_unit"), "sensors.counts_per_unit", n, gt=0, param=True)
    raw = m.get("counts_per_rev")
    per_rev = vector(ctx, raw, "sensors.counts_per_rev", n, gt=0, param=True)
    for ax in axes:
        if ax.motion != "rotary":
            raise ctx.error("sensors.counts_per_rev", f"axis {ax.name} is linear: it has no revolutions; give "
                            "counts_per_unit (counts per m) instead")
    gear = vector(ctx, m.get("gear", 1.0), "sensors.gear", n, gt=0, param=True)
    counts = tuple(c * g / (2 * math.pi) for c, g in zip(per_rev, gear))
    for k, (ax, c) in enumerate(zip(axes, counts)):
        if not PARAM_RANGE[0] <= c <= PARAM_RANGE[1]:
            raise ctx.error(_entry("sensors.counts_per_rev", raw, k), f"axis {ax.name}: counts_per_rev x gear / "
                            f"(2 pi) = {c:.3g} counts/rad must lie within {PARAM_RANGE[0]:g} to {PARAM_RANGE[1]:g}")
    return counts


def _whole_choice(ctx: Ctx, value, path: str, n: int, allowed: tuple[int, ...]) -> tuple[int, ...]:
    """A scalar or per-axis whole number, each one of `allowed`."""
    if isinstance(value, list):
        if len(value) != n:
            raise ctx.error(path, f"must be a scalar or a list of {n} numbers (one per axis), got {len(value)}")
        return tuple(_one_of(ctx, v, f"{path}[{i}]", allowed) for i, v in enumerate(value))
    return (_one_of(ctx, value, path, allowed),) * n


def _one_of(ctx: Ctx, value, path: str, allowed: tuple[int, ...]) -> int:
    """One number that must be one of the whole numbers `allowed`."""
    x = number(ctx, value, path)
    if x not in allowed:
        raise ctx.error(path, f"must be {' or '.join(map(str, allowed))}, got {x:g}")
    return int(x)


def _read_estimator(ctx: Ctx, value, n: int, ts: float) -> tuple[str, tuple[float, ...]]:
    """(type, bandwidth per axis) of `sensors.estimator`, the bandwidth checked against the sample time."""
    e = Map(ctx, value, "sensors.estimator", ("type", "bandwidth"))
    kind = choice(ctx, e.required("type"), "sensors.estimator.type", ESTIMATORS)
    raw = e.required("bandwidth")
    bandwidth = vector(ctx, raw, "sensors.estimator.bandwidth", n, gt=0, param=True)
    for k, bw in enumerate(bandwidth):
        _check_bandwidth(ctx, kind, bw, ts, _entry("sensors.estimator.bandwidth", raw, k))
    return kind, bandwidth


def _check_bandwidth(ctx: Ctx, kind: str, bw: float, ts: float, path: str) -> None:
    """The discrete estimator of bandwidth bw at sample time ts stays close to its continuous design."""
    if kind == "pll":
        kp = 2.0 * bw                       # the tracking loop's proportional gain (estimator.pll_gains)
        if ts * kp >= 1.0:
            raise ctx.error(path, f"a pll's tracking gain kp = 2 x bandwidth = {kp:g} 1/s makes sample_time x kp "
                            f"= {ts * kp:.3g} >= 1: a root of the discrete loop on or past z = 0 (an alternating mode, not the "
                            f"critically damped design); the bandwidth must "
                            f"be < 1 / (2 sample_time) = {0.5 / ts:g} rad/s, got {bw:g}")
    elif bw * ts > POLE_MAX:
        raise ctx.error(path, f"bandwidth x sample_time = {bw * ts:.3g} > {POLE_MAX:g}: the {kind} estimator's "
                        f"discrete pole exp(-bandwidth sample_time) would be too far from the continuous design; "
                        f"the bandwidth must be <= {POLE_MAX:g} / sample_time = {POLE_MAX / ts:g} rad/s, "
                        f"got {bw:g}")


def default_velocity_error(sensors: Sensors, sample_time: float, k: int) -> float:
    """acceptance.velocity_error_max's default for axis k: the RMS quantization error of a plain backward
    difference, one count / (sample_time sqrt 6)."""
    return sensors.count(k) / (sample_time * math.sqrt(6.0))
