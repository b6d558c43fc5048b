"""The `simulation` and `acceptance` sections of spec format v1: the validation scenario (true
plant, reference, events, uncertainty ranges) and the limits it is judged by, with the checks that a
limit can be measured at all in that scenario (some only with the top-level `sensors` section,
sensors.py). loader.py reads the rest of the format and calls these; the meaning of every key is in
docs/spec.md.
"""

from __future__ import annotations

import dataclasses
import math
import struct

from .model import (DELAY_MARGIN_MIN, FAULTS, GAIN_MARGIN_MIN, PHASE_MARGIN_MIN, REST_TIME_MAX, RIPPLE_MAX,
                    SATURATION_MAX, SENSITIVITY_PEAK_MAX, SETTLING_BAND, TRIP_TIME_MAX, Acceptance, Event, Plant,
                    Reference, Sensors, Simulation, StepDisturbance, Supervision, Uncertainty)
from .reader import PARAM_RANGE, Ctx, Map, choice, describe, number, prefix_hint, short, vector

# positions the simulation starts at or tracks: within what every real type (float too) represents
POSITION = {"ge": -1e12, "le": 1e12}
REFERENCE_KEYS = ("value", "type", "amplitude", "frequency", "offset", "phase")   # of both reference types
MAX_STEPS = 5e7       # samples of one simulation: well within a 32-bit C long (<name>_sim.c counts in long)
MOVED = ("moved to the top-level `sensors` section (encoder counts in, velocity estimated inside the "
         "controller): see docs/spec.md")


def read_simulation(ctx: Ctx, value, n: int, ts: float, inertia: tuple[float, ...] | None = None,
                    sensors: Sensors | None = None) -> Simulation:
    """`inertia`: the axes' nominal inertia, to check the true inertia (times inertia_scale) too.
    `sensors`: the top-level section (None without one): an encoder_frozen fault freezes its counter."""
    inertia = inertia or (1.0,) * n
    m = Map(ctx, value, "simulation", ("duration", "plant", "reference", "events", "sensors", "record_interval",
                                        "uncertainty", "initial_position"))
    duration = number(ctx, m.get("duration", 5.0), "simulation.duration", gt=0, le=600,
                      hint=prefix_hint("seconds", ts, 600.0, ratio=1.0))
    # the simulation's step count (a C long in <name>_sim.c, at least 32 bits) and at least one step
    if duration / ts > MAX_STEPS:
        raise ctx.error("simulation.duration", f"{duration:g} s is {duration / ts:.3g} samples; at most 5e7")
    if duration < ts:
        raise ctx.error("simulation.duration", f"must be at least one sample (sample_time {ts:g} s), got {duration:g}")
    plant = _read_plant(ctx, m.get("plant", {}), n, inertia, ts, duration)
    reference = _read_reference(ctx, m.get("reference", {"type": "constant", "value": 1.0}), n, ts)
    events = []
    raw_events = m.get("events", [])
    if not isinstance(raw_events, list):
        raise ctx.error("simulation.events", f"must be a list of events, got {describe(raw_events)}")
    for i, item in enumerate(raw_events):
        path = f"simulation.events[{i}]"
        e = Map(ctx, item, path, ("at", "axis", "tracking", "fault", "torque"))
        at = number(ctx, e.required("at"), f"{path}.at", ge=0)
        if at > duration:
            extra = prefix_hint("seconds", 0.0, duration)(at)
            raise ctx.error(f"{path}.at", f"{at:g} s is after the end of the simulation "
                            f"(simulation.duration {duration:g} s): the event would never happen"
                            + (f"; {extra}" if extra else ""))
        axis = e.required("axis")
        if isinstance(axis, bool) or not isinstance(axis, int) or not 0 <= axis < n:
            raise ctx.error(f"{path}.axis", f"must be an axis index from 0 to {n - 1}, got {short(axis)}")
        events.append(_read_event_kind(ctx, e, path, at, axis, sensors))
    events.sort(key=lambda ev: ev.at)
    if m.has("sensors"):        # the old form: a known key only to say where it went
        raise ctx.error("simulation.sensors", MOVED)
    default_record = max(ts, min(1e-3, duration / 5000.0))
    # at most the duration: the number of samples between rows is a C long in <name>_sim.c
    record = number(ctx, m.get("record_interval", default_record), "simulation.record_interval", gt=0,
                    le=duration, hint=prefix_hint("seconds", ts, duration))
    if record < ts:
        raise ctx.error("simulation.record_interval", f"must be >= sample_time ({ts:g}), got {record:g}")
    if duration / record > 2e6:
        raise ctx.error("simulation.record_interval", "would record more than 2e6 rows; choose a larger interval")
    initial = vector(ctx, m.get("initial_position", 0.0), "simulation.initial_position", n,
                     **POSITION)
    return Simulation(duration, plant, reference, tuple(events), record,
                      _read_uncertainty(ctx, m.get("uncertainty", {}), inertia), initial)


def _read_event_kind(ctx: Ctx, e: Map, path: str, at: float, axis: int, sensors: Sensors | None) -> Event:
    """The event's `tracking` (lost, restored) or `fault` (the machine breaks), exactly one of them,
    with the fault's `torque` where it has one."""
    if e.has("tracking") and e.has("fault"):
        raise ctx.error(path, "needs exactly one of tracking or fault, got both: write two events")
    if not e.has("fault"):          # a tracking event (neither key: tracking is reported missing)
        if not e.has("tracking"):
            raise ctx.error(f"{path}.tracking", "is required: an event needs exactly one of tracking or fault")
        tracking = choice(ctx, e.get("tracking"), f"{path}.tracking", ("lost", "restored"))
        if e.has("torque"):
            raise ctx.error(f"{path}.torque", "applies only to a fault event (jam or binding), not to a "
                            "tracking event")
        return Event(at, axis, tracking=tracking)
    fault = choice(ctx, e.get("fault"), f"{path}.fault", FAULTS)
    if fault == "encoder_frozen" and sensors is None:
        raise ctx.error(f"{path}.fault", "encoder_frozen freezes the axis's encoder counter, and the spec has no "
                        "sensors section (without one the controller is handed position and velocity)")
    torque = 0.0
    if fault in ("jam", "binding"):
        what = ("the friction that resists the axis's motion from `at` on (its magnitude)" if fault == "jam" else
                "the growth of the axis's friction, torque per second from `at` on")
        raw = e.get("torque")
        if raw is None:
            raise ctx.error(f"{path}.torque", f"is required for fault {fault}: {what}")
        torque = number(ctx, raw, f"{path}.torque", param=True)
        if torque == 0:
            raise ctx.error(f"{path}.torque", f"must be nonzero: {what} (0 would be no fault)")
        if fault == "binding" and torque < 0:
            raise ctx.error(f"{path}.torque", f"must be > 0 for fault binding: {what}; a friction that "
                            f"shrinks below zero would drive the axis, got {torque:g}")
    elif e.has("torque"):
        raise ctx.error(f"{path}.torque", f"applies only to fault jam or binding, not to {fault}")
    return Event(at, axis, fault=fault, torque=torque)


def _read_plant(ctx: Ctx, value, n: int, inertia: tuple[float, ...], ts: float, duration: float) -> Plant:
    p = Map(ctx, value, "simulation.plant", ("inertia_scale", "dynamics", "viscous", "coulomb", "coupling_stiffness", "load",
                                             "step_disturbance") + COMPLIANCE_KEYS)
    step = None
    if p.has("step_disturbance"):
        s = Map(ctx, p.get("step_disturbance"), "simulation.plant.step_disturbance", ("at", "torque"))
        step = StepDisturbance(number(ctx, s.required("at"), "simulation.plant.step_disturbance.at", ge=0),
                               vector(ctx, s.required("torque"), "simulation.plant.step_disturbance.torque", n))
    scale = vector(ctx, p.get("inertia_scale", 1.0), "simulation.plant.inertia_scale", n, gt=0, param=True)
    path = "simulation.plant.inertia_scale" + ("" if not isinstance(p.get("inertia_scale"), list) else "[{k}]")
    true = tuple(true_inertia(ctx, a, s_k, path.format(k=k), k) for k, (a, s_k) in enumerate(zip(inertia, scale)))
    plant = Plant(
        inertia_scale=scale,
        viscous=vector(ctx, p.get("viscous", 0.0), "simulation.plant.viscous", n, ge=0),
        coulomb=vector(ctx, p.get("coulomb", 0.0), "simulation.plant.coulomb", n, ge=0),
        coupling_stiffness=number(ctx, p.get("coupling_stiffness", 0.0), "simulation.plant.coupling_stiffness", ge=0),
        load=vector(ctx, p.get("load", 0.0), "simulation.plant.load", n),
        step_disturbance=step)
    return _read_compliance(ctx, p, plant, true, ts, duration)


COMPLIANCE_KEYS = ("load_inertia", "stiffness", "damping", "encoder")
MAX_SUBSTEPS = 1000          # RK4 steps per sample of the validation simulation (Plant.substeps)
MAX_SUBSTEPS_TOTAL = 2e8     # ... and over the whole run


def _at(p: Map, key: str, k: int) -> str:
    """The path of axis k's value of a per-axis plant key (the key itself when it was a scalar)."""
    return f"simulation.plant.{key}" + (f"[{k}]" if isinstance(p.get(key), list) else "")


def _read_compliance(ctx: Ctx, p: Map, plant: Plant, true: tuple[float, ...], ts: float, duration: float) -> Plant:
    """The two-mass drives (docs/spec.md): of each axis's true inertia a s, load_inertia sits behind a transmission
    of the given stiffness and damping; the motor side, the rest, must be > 0. None declared: `plant` as it is."""
    n = len(true)
    given = [key for key in COMPLIANCE_KEYS if p.has(key)]
    if not given:
        return plant
    if not p.has("load_inertia"):
        raise ctx.error(f"simulation.plant.{given[0]}", "describes a compliant transmission, and "
                        "simulation.plant.load_inertia (the inertia behind it) is not given: every axis is rigid")
    j_l = vector(ctx, p.get("load_inertia"), "simulation.plant.load_inertia", n, ge=0, param=True)
    compliant = [k for k in range(n) if j_l[k] > 0]
    if not compliant:
        raise ctx.error("simulation.plant.load_inertia", "is 0 on every axis: every axis is rigid; drop the "
                        "compliance keys or give an axis a load inertia")
    for k in compliant:
        if j_l[k] >= true[k]:
            raise ctx.error(_at(p, "load_inertia", k), f"must be below the axis's true inertia {true[k]:.4g} "
                            f"(inertia x inertia_scale: the motor side keeps the rest), got {j_l[k]:g}")
        if not PARAM_RANGE[0] <= true[k] - j_l[k]:
            raise ctx.error(_at(p, "load_inertia", k), f"leaves the motor side {true[k] - j_l[k]:.3g} of the true "
                            f"inertia {true[k]:.4g}: below {PARAM_RANGE[0]:g}")
    if not p.has("stiffness"):
        raise ctx.error("simulation.plant.stiffness", f"is required where load_inertia > 0 (axis {compliant[0]}): "
                        "the transmission's stiffness, torque per unit of twist")
    stiffness = vector(ctx, p.get("stiffness"), "simulation.plant.stiffness", n, ge=0, param=True)
    for k in compliant:
        if stiffness[k] <= 0:
            raise ctx.error(_at(p, "stiffness", k), f"must be > 0 where load_inertia > 0 (axis {k}), got "
                            f"{stiffness[k]:g}; a rigid axis has load_inertia 0")
    damping = vector(ctx, p.get("damping", 0.0), "simulation.plant.damping", n, ge=0)
    raw = p.get("encoder", "motor")
    encoder = (tuple(choice(ctx, v, f"simulation.plant.encoder[{k}]", ("motor", "load")) for k, v in enumerate(raw))
               if isinstance(raw, list) else (choice(ctx, raw, "simulation.plant.encoder", ("motor", "load")),) * n)
    if len(encoder) != n:
        raise ctx.error("simulation.plant.encoder", f"must be motor, load or a list of {n} of them (one per "
                        f"axis), got {len(encoder)}")
    out = dataclasses.replace(plant, load_inertia=j_l, stiffness=stiffness, damping=damping, encoder=encoder)
    m = out.substeps(true, ts)
    if m > MAX_SUBSTEPS or m * duration / ts > MAX_SUBSTEPS_TOTAL:
        k = max(compliant, key=lambda j: out.fastest_rate(j, true[j]))
        rate = out.fastest_rate(k, true[k])
        inv = 1 / j_l[k] + 1 / (true[k] - j_l[k])
        what = "damping" if (damping[k] * inv) ** 2 > 4 * stiffness[k] * inv else "stiffness"    # overdamped
        raise ctx.error(_at(p, what, k), f"makes axis {k}'s transmission as fast as {rate / (2 * math.pi):.4g} Hz: "
                        f"the simulation would take {m} RK4 steps per sample (at least 20 per period) and "
                        f"{m * duration / ts:.3g} in all; at most {MAX_SUBSTEPS} and {MAX_SUBSTEPS_TOTAL:g}. "
                        "So stiff a transmission is rigid at this sample time: give the axis load_inertia 0")
    return out


def true_inertia(ctx: Ctx, a: float, scale: float, path: str, k: int) -> float:
    """The simulated plant's inertia a_k s_k, written into <name>_sim.c: within the magnitude range of
    the nominal inertia (PARAM_RANGE), so that it and its reciprocal are normal, finite doubles."""
    product = a * scale
    if not PARAM_RANGE[0] <= product <= PARAM_RANGE[1]:
        raise ctx.error(path, f"the true inertia of axis {k}, inertia x inertia_scale = {a:g} x {scale:g} = "
                              f"{product:g}, must lie within {PARAM_RANGE[0]:g} to {PARAM_RANGE[1]:g}, as the "
                              "nominal inertia does")
    return product


def _read_reference(ctx: Ctx, r, n: int, ts: float) -> Reference:
    if not isinstance(r, dict):
        raise ctx.error("simulation.reference", f"must be a mapping, got {describe(r)}")
    rtype = choice(ctx, r.get("type"), "simulation.reference.type", ("constant", "sine"))
    if rtype == "constant":
        rm = Map(ctx, r, "simulation.reference", ("type", "value"), null_ok=REFERENCE_KEYS)
        return Reference("constant", vector(ctx, rm.required("value"), "simulation.reference.value", n,
                                            **POSITION), 0.0)
    rm = Map(ctx, r, "simulation.reference", REFERENCE_KEYS[1:], null_ok=REFERENCE_KEYS)

    def rad_per_s(f: float) -> str | None:
        hz = f / (2 * math.pi)
        return f"the frequency is in Hz; if {f:g} is in rad/s, write {hz:.4g}" if hz < 0.5 / ts else None
    return Reference("sine", vector(ctx, rm.required("amplitude"), "simulation.reference.amplitude", n, **POSITION),
                     number(ctx, rm.required("frequency"), "simulation.reference.frequency", gt=0, lt=0.5 / ts,
                            param=True, hint=rad_per_s),
                     vector(ctx, rm.get("offset", 0.0), "simulation.reference.offset", n, **POSITION),
                     vector(ctx, rm.get("phase", 0.0), "simulation.reference.phase", n, **POSITION))


UNCERTAIN = {"inertia_scale": {"gt": 0, "param": True}, "viscous": {"ge": 0}, "coulomb": {"ge": 0},
             "coupling_stiffness": {"ge": 0}, "load": {}, "step_torque": {}}


def _read_uncertainty(ctx: Ctx, value, inertia: tuple[float, ...]) -> Uncertainty:
    m = Map(ctx, value, "simulation.uncertainty", tuple(UNCERTAIN) + ("seed",))
    ranges = []
    for key, bounds in UNCERTAIN.items():
        if m.get(key) is None:
            continue
        path = f"simulation.uncertainty.{key}"
        pair = m.get(key)
        if not isinstance(pair, list) or len(pair) != 2:
            raise ctx.error(path, f"must be a range [low, high], got {describe(pair)}")
        lo = number(ctx, pair[0], f"{path}[0]", **bounds)
        hi = number(ctx, pair[1], f"{path}[1]", **bounds)
        if hi < lo:
            raise ctx.error(path, f"must be [low, high] with low <= high, got [{lo:g}, {hi:g}]")
        if key == "inertia_scale":      # every drawn true inertia must be one the simulation can hold
            for k, a in enumerate(inertia):
                true_inertia(ctx, a, lo, f"{path}[0]", k)
                true_inertia(ctx, a, hi, f"{path}[1]", k)
        ranges.append((key, lo, hi))
    seed = m.get("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 63:
        raise ctx.error("simulation.uncertainty.seed", f"must be a whole number >= 0, got {short(seed)}")
    return Uncertainty(tuple(ranges), seed)


def _to_float32(x: float) -> float:
    """x (within float range: positions are bounded by POSITION) rounded to the nearest float, as the
    C conversion in a float build does."""
    return struct.unpack("f", struct.pack("f", x))[0]


def _resolution(x: float, real: str) -> float:
    """The spacing of the real type's numbers at |x| (one unit in the last place)."""
    if real == "double":
        return math.ulp(x)
    return 2.0 ** max(math.frexp(abs(x))[1] - 24, -149) if x else 2.0 ** -149


LIMITS = ("settling_time_max", "steady_state_error_max", "sync_error_max", "peak_error_max")
SENSED = ("torque_ripple_max", "velocity_error_max")     # figures of the encoder and the estimator
SUPERVISED = ("trip_time_max", "rest_time_max")          # figures of the supervisor's trip
MARGINS = {"sensitivity_peak_max": SENSITIVITY_PEAK_MAX, "phase_margin_min": PHASE_MARGIN_MIN,   # of every loop
           "gain_margin_min": GAIN_MARGIN_MIN, "delay_margin_min": DELAY_MARGIN_MIN}


def read_acceptance(ctx: Ctx, value, sim: Simulation, axes, task: bool, real: str, sensors: Sensors | None,
                    synchronizes: bool = True, redundant: bool | None = None,
                    supervision: Supervision | None = None) -> Acceptance:
    """`sensors`: the top-level section (None without one): its counts bound the settling band, and
    the ripple and velocity-error limits are measured only with it. `supervision`: the top-level
    section (None without one): the trip and rest times are judged only with it. `redundant`: the mode is
    coupled_control, where verify simulates the loss of each axis (so a recovery time exists without
    an event); None: not said, known only for the task modes (never redundant), and the other modes'
    recovery_time_max without an event is then left to verify (a failing check)."""
    m = Map(ctx, value, "acceptance", LIMITS + ("torque_ripple_max", "saturation_max", "velocity_error_max",
                                                 "recovery_time_max") + SUPERVISED + tuple(MARGINS))
    vals = [None if not m.has(k) else number(ctx, m.get(k), f"acceptance.{k}", gt=0) for k in LIMITS]
    for key in SENSED:
        if m.has(key) and sensors is None:
            raise ctx.error(f"acceptance.{key}", "measured only with a sensors section (encoder counts in, "
                            "velocity estimated inside the controller), and the spec has none")
    ripple = number(ctx, m.get("torque_ripple_max", RIPPLE_MAX), "acceptance.torque_ripple_max", gt=0)
    saturation = number(ctx, m.get("saturation_max", SATURATION_MAX), "acceptance.saturation_max", ge=0, le=1,
                        hint=_fraction_hint)
    velocity = m.get("velocity_error_max")
    if velocity is not None:
        velocity = number(ctx, velocity, "acceptance.velocity_error_max", gt=0)
    for key in ("torque_ripple_max", "saturation_max"):
        if m.has(key) and all(ax.torque_limit is None for ax in axes):
            raise ctx.error(f"acceptance.{key}", "measured only on axes with a torque_limit (it is a fraction "
                            "of it), and no axis has one")
    recovery = m.get("recovery_time_max")
    if recovery is not None:
        recovery = number(ctx, recovery, "acceptance.recovery_time_max", gt=0)
    for key in SUPERVISED:
        if m.has(key) and supervision is None:
            raise ctx.error(f"acceptance.{key}", "judged only with a supervision section (the limits the "
                            "generated step watches, and its trip), and the spec has none")
    trip = number(ctx, m.get("trip_time_max", TRIP_TIME_MAX), "acceptance.trip_time_max", gt=0)
    rest = number(ctx, m.get("rest_time_max", REST_TIME_MAX), "acceptance.rest_time_max", gt=0)
    margins = {k: number(ctx, m.get(k, default), f"acceptance.{k}", gt=0) for k, default in MARGINS.items()}
    acc = Acceptance(*vals, torque_ripple_max=ripple, saturation_max=saturation, velocity_error_max=velocity,
                     recovery_time_max=recovery, trip_time_max=trip, rest_time_max=rest, **margins)
    # a limit on a figure the simulation never measures would fail every verify: say so now
    if acc.settling_time_max is not None:
        _check_settling(ctx, sim, axes, task, real, sensors)
    if acc.sync_error_max is not None and not synchronizes:
        raise ctx.error("acceptance.sync_error_max", "mode 'task' synchronizes nothing (its error is h(q) - h_ref "
                        "alone), so there is no synchronization error to limit; use task_sync or "
                        "task_coupled_error, or drop the key")
    # the peak error and the recovery time are figures of a tracking loss: fault events do not count
    tracking = [ev for ev in sim.events if ev.tracking is not None]
    none = ("simulation.events is empty" if not sim.events else
            "simulation.events holds no tracking event (only faults, which the supervisor's trip and rest "
            "times judge)")
    if acc.peak_error_max is not None and not tracking:
        raise ctx.error("acceptance.peak_error_max", f"the peak error is measured after the first event, and {none}")
    if acc.recovery_time_max is not None and not tracking and (redundant is False or (redundant is None and task)):
        raise ctx.error("acceptance.recovery_time_max", f"measured only after an event, and {none}: add one "
                        "(an axis's tracking lost at some time)" +
                        (" or drop the key; the task modes have no redundant loop, so verify simulates no loss"
                         if task else ", or use mode coupled_control, where verify simulates the loss of each axis"))
    return acc


def _fraction_hint(value: float) -> str | None:
    """A fraction written as a percentage (5 for 0.05)."""
    return f"it is a fraction, not a percentage; did you mean {value / 100:g}?" if 1 < value <= 100 else None


def _check_settling(ctx: Ctx, sim: Simulation, axes, task: bool, real: str, sensors: Sensors | None) -> None:
    """The settling time can be measured: a constant reference, and a settling band the controller sees."""
    if sim.reference.type != "constant":
        raise ctx.error("acceptance.settling_time_max", "the settling time is measured only for a constant "
                        f"reference, and simulation.reference.type is {sim.reference.type!r}")
    start = sim.initial_position or (0.0,) * len(axes)
    # the controller sees q and ref in its real type, q through the encoder if there is one: the
    # settling band, a fraction of the initial error it sees, must be at least the spacing of that
    # type's numbers there and one encoder count (in a float build a start and a reference that
    # round to the same float leave no error at all)
    as_real = _to_float32 if real == "float" else float
    for k, (ax, r, q0) in enumerate(zip(axes, sim.reference.value, start)):
        if task:                         # task modes: e(0) = h(q0) - ref, known only after design
            continue
        where = f"(simulation.reference.value[{k}])"
        unit = ax.position_unit
        if r == q0:
            raise ctx.error("acceptance.settling_time_max", f"axis {ax.name} starts at its reference "
                            f"({r:g}): with no initial error there is no settling time to measure {where}")
        count = sensors.count(k) if sensors is not None else 0.0
        band = SETTLING_BAND * abs(as_real(r) - as_real(q0))
        spacing = _resolution(max(abs(r), abs(q0)), real)
        if band < max(spacing, count):
            what = (f"one encoder count ({count:.3g} {unit})" if count > spacing else
                    f"the spacing of {real} numbers there ({spacing:.3g} {unit})")
            raise ctx.error("acceptance.settling_time_max", f"axis {ax.name} starts {abs(r - q0):.3g} {unit} "
                            f"from its reference {r!r}: the settling band, {SETTLING_BAND:.0%} of the "
                            f"initial error the controller sees, is {band:.3g} {unit}, finer than {what}, "
                            f"so it cannot be measured {where}")
