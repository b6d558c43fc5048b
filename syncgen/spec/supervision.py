"""The top-level `supervision` section of spec format v1: the limits the generated step watches (the
following error, the synchronization error, the encoder's count jump) and what it does when one trips
(brake on the velocity, or zero torque), with the sync-effort warning. loader.py calls
`read_supervision`; the meaning of every key is in docs/spec.md.
"""

from __future__ import annotations

from .model import BRAKE_RATE, SUPERVISION_ACTIONS, TASK_MODES, Axis, Mode, Sensors, Supervision, SyncEffort
from .reader import Ctx, Map, choice, number, vector

KEYS = ("following_error", "sync_error", "count_jump", "action", "brake_rate", "sync_effort")
LIMITS = KEYS[:3]
BRAKE_POLE_MAX = 0.5      # brake_rate x sample_time at most this
BRAKE_BANDWIDTH = 4.0     # with sensors: brake_rate at most the estimator's bandwidth / this
MAX_SAMPLES = 2 ** 24      # the step's timer adds sample_time per step: in float it stops growing past 2^24


def read_supervision(ctx: Ctx, value, axes: tuple[Axis, ...], mode: Mode, sample_time: float,
                     sensors: Sensors | None) -> Supervision:
    """The checked `supervision` section. `sensors`: the top-level section (None without one): the
    count jump is measured only with it, and the brake then runs on its estimated velocity."""
    m = Map(ctx, value, "supervision", KEYS)
    n = len(axes)
    if not any(m.has(key) for key in LIMITS):
        raise ctx.error("supervision", "needs at least one limit: following_error, sync_error or count_jump")
    following = None
    if m.has("following_error"):
        following = vector(ctx, m.get("following_error"), "supervision.following_error", n, gt=0, param=True)
    sync = None
    if m.has("sync_error"):
        if mode in TASK_MODES:
            raise ctx.error("supervision.sync_error", f"does not apply to mode {mode.value!r}: the task coordinates "
                            "need not share a unit; use following_error")
        if n < 2:
            raise ctx.error("supervision.sync_error", "needs at least two axes: the spread max_k e_k - min_k e_k "
                            "of a single axis is always 0")
        sync = number(ctx, m.get("sync_error"), "supervision.sync_error", gt=0, param=True)
    jump = None
    if m.has("count_jump"):
        if sensors is None:
            raise ctx.error("supervision.count_jump", "counts are measured only with a sensors section (encoder "
                            "counts in), and the spec has none")
        jump = _read_count_jump(ctx, m.get("count_jump"), axes, sensors)
    action = choice(ctx, m.get("action", "brake"), "supervision.action", SUPERVISION_ACTIONS)
    brake_rate = 0.0         # zero_torque: no brake (the brake's torque -sat(a_k 0 w_k) is zero torque)
    if action == "zero_torque":
        if m.has("brake_rate"):
            raise ctx.error("supervision.brake_rate", "no brake with action zero_torque: drop the key, or use "
                            "action brake")
    else:
        brake_rate = _read_brake_rate(ctx, m, sample_time, sensors)
    effort = None
    if m.has("sync_effort"):
        effort = _read_sync_effort(ctx, m.get("sync_effort"), axes, sample_time)
    return Supervision(following, sync, jump, action, brake_rate, effort)


def _read_count_jump(ctx: Ctx, value, axes: tuple[Axis, ...], sensors: Sensors) -> tuple[int, ...]:
    """Per axis: a whole number of counts >= 1, below half the counter's range (the counter is unwrapped
    by the modular difference of two values, so a larger jump could not be told from its wrap)."""
    path, n = "supervision.count_jump", len(axes)
    if isinstance(value, list):
        if len(value) != n:
            raise ctx.error(path, f"must be a scalar or a list of {n} numbers (one per axis), got {len(value)}")
        entries = [(v, f"{path}[{k}]") for k, v in enumerate(value)]
    else:
        entries = [(value, path)] * n
    jumps = []
    for k, (v, where) in enumerate(entries):
        x = number(ctx, v, where, ge=1)
        if x != int(x):
            raise ctx.error(where, f"must be a whole number of counts, got {x:g}")
        bits = sensors.counter_bits[k]
        half = 2 ** (bits - 1)
        if x >= half:
            raise ctx.error(where, f"axis {axes[k].name}: must be below half the range of its {bits}-bit counter, "
                            f"2^{bits - 1} = {half} counts (a larger jump cannot be told from the counter's "
                            f"wrap), got {x:g}")
        jumps.append(int(x))
    return tuple(jumps)


def _read_brake_rate(ctx: Ctx, m: Map, ts: float, sensors: Sensors | None) -> float:
    """The brake's rate, given or the default, checked against the sample time and the estimator."""
    path = "supervision.brake_rate"
    given = m.has("brake_rate")
    rate = number(ctx, m.get("brake_rate"), path, gt=0, param=True) if given else BRAKE_RATE
    what = "" if given else f"the default brake_rate ({BRAKE_RATE:g} 1/s): "
    fix = "" if given else "; give a smaller supervision.brake_rate"
    if rate * ts > BRAKE_POLE_MAX:
        raise ctx.error(path, f"{what}brake_rate x sample_time = {rate * ts:.3g} > {BRAKE_POLE_MAX:g}: the discrete "
                        f"brake would overshoot rest; brake_rate must be <= {BRAKE_POLE_MAX:g} / sample_time = "
                        f"{BRAKE_POLE_MAX / ts:g} 1/s, got {rate:g}{fix}")
    if sensors is not None:
        bw = min(sensors.bandwidth)
        if rate > bw / BRAKE_BANDWIDTH:
            raise ctx.error(path, f"{what}the brake runs on the estimated velocity, so it must be slower than the "
                            f"estimator: brake_rate must be <= min(sensors.estimator.bandwidth) / "
                            f"{BRAKE_BANDWIDTH:g} = {bw / BRAKE_BANDWIDTH:g} 1/s, got {rate:g}{fix}")
    return rate


def _read_sync_effort(ctx: Ctx, value, axes: tuple[Axis, ...], ts: float) -> SyncEffort:
    path = "supervision.sync_effort"
    e = Map(ctx, value, path, ("fraction", "time"))
    if len(axes) < 2:
        raise ctx.error(path, "needs at least two axes: the spread of the torques of a single axis is always 0")
    for ax in axes:
        if ax.torque_limit is None:
            raise ctx.error(path, f"the spread is of the torques as fractions of their limits, and axis {ax.name} "
                            "has no torque_limit: give every axis one")
    fraction = number(ctx, e.required("fraction"), f"{path}.fraction", gt=0, lt=2, param=True)
    time = number(ctx, e.required("time"), f"{path}.time", gt=0, param=True)
    if time < ts:
        raise ctx.error(f"{path}.time", f"must be >= sample_time ({ts:g} s), got {time:g}")
    if time / ts > MAX_SAMPLES:
        raise ctx.error(f"{path}.time", f"{time:g} s is {time / ts:.3g} samples; at most 2^24 (the step's timer "
                        "adds one sample time per step, and a float timer stops growing past 2^24 of them)")
    return SyncEffort(fraction, time)
