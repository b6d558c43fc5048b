"""Spec format v1: YAML in, a frozen, fully checked `Spec` out.

Every check names the YAML path (and line) of the value it rejects. The meaning, units, range
and default of every key are documented in docs/spec.md; DESIGN.md's keys are a contract.
A spec is checked against the published JSON Schema (schema.py, `syncgen schema`) first, then read
and checked for its semantics here; both report YAML paths.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import math
import struct
from pathlib import Path

from .errors import SpecError
from .model import (MATRIX_MODES, NAMED_MATRICES, SETTLING_BAND, TASK_MODES, Acceptance, Axis,  # noqa: F401
                    ConvergenceLaw, Coupling, Event, Law, Loop, Mode, Plant, Reference, Sensors, Simulation, Spec,
                    StepDisturbance, Task, Uncertainty)   # the model, re-exported: syncgen.spec.Mode etc. keep working
from .reader import Ctx, Map, choice, describe, identifier, number, short, vector
from .yamlload import MAX_BYTES, load_yaml

FORMAT_VERSION = 1
MAX_AXES = 256


def load(path: str | Path) -> Spec:
    """Read and validate the spec file at `path`."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            data = f.read(MAX_BYTES + 1)    # bounded: the spec might be /dev/zero or a huge file
    except OSError as exc:
        raise SpecError(f"cannot read the spec: {exc.strerror}", source=str(path)) from None
    if len(data) > MAX_BYTES:
        raise SpecError(f"file is more than {MAX_BYTES} bytes; a spec may be at most {MAX_BYTES}", source=str(path))
    return loads(data, source=str(path))


def loads(data: bytes | str, source: str = "<spec>") -> Spec:
    """Validate spec text (bytes are what is hashed, so pass bytes where you have them)."""
    if isinstance(data, str):
        data = data.encode("utf-8")
    tree, lines = load_yaml(data, source)
    ctx = Ctx(lines, source)
    sha = hashlib.sha256(data).hexdigest()
    problem = schema_problem(tree)
    if problem is not None:
        # The published schema refuses the spec. The semantic reader refuses it too in practice,
        # with a message that names the allowed values (and suggests a key for a typo): use its
        # words, and the schema's own only where the reader would have accepted the spec.
        _read_spec(ctx, tree, sha)
        raise ctx.error(*problem)
    return _read_spec(ctx, tree, sha)


def _without_nulls(value):
    """A null value means the key is absent (the reader's rule), so the schema does not see it."""
    if isinstance(value, dict):
        return {k: _without_nulls(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_without_nulls(v) for v in value]
    return value


def schema_problem(tree) -> tuple[str, str] | None:
    """The first place where `tree` breaks the published JSON Schema, as (YAML path, message)."""
    import jsonschema

    from .schema import SCHEMA
    # the first error, not the best of all: a 1 MiB list of axes fails `maxItems` before its items are read
    error = next(iter(jsonschema.Draft202012Validator(SCHEMA).iter_errors(_without_nulls(tree))), None)
    if error is None:
        return None
    path = ""
    for part in error.absolute_path:
        path = f"{path}[{part}]" if isinstance(part, int) else (f"{path}.{part}" if path else str(part))
    return path or "(document)", f"does not match the spec schema: {error.message}"


def _read_spec(ctx: Ctx, tree, sha: str) -> Spec:
    top = Map(ctx, tree, "", ("syncgen", "name", "description", "sample_time", "real", "axes",
                               "disturbance_observer", "coupling", "task", "control", "simulation",
                               "acceptance"))
    version = top.required("syncgen")
    if isinstance(version, bool) or version != FORMAT_VERSION:
        raise ctx.error("syncgen", f"spec format version {short(version)} is not known to this syncgen "
                                   f"(it reads version {FORMAT_VERSION})")
    name = identifier(ctx, top.required("name"), "name")
    description = top.optional("description", "")
    if not isinstance(description, str):
        raise ctx.error("description", f"must be text, got {describe(description)}")
    if len(description) > 4000:
        raise ctx.error("description", "must be at most 4000 characters")
    sample_time = number(ctx, top.required("sample_time"), "sample_time", gt=0, le=1.0, param=True)
    real = choice(ctx, top.get("real", "double"), "real", ("double", "float"))

    axes = _read_axes(ctx, top.required("axes"))
    n = len(axes)
    dob = None
    if top.get("disturbance_observer") is not None:
        m = Map(ctx, top.get("disturbance_observer"), "disturbance_observer", ("gain",))
        dob = vector(ctx, m.required("gain"), "disturbance_observer.gain", n, gt=0, param=True)

    coupling = _read_coupling(ctx, top.required("coupling"), n)
    task = None
    if coupling.mode in TASK_MODES:
        task = _read_task(ctx, top.required("task"), axes)
    elif top.has("task"):
        raise ctx.error("task", f"applies only to the task modes, not to mode {coupling.mode.value!r}")

    control_map = Map(ctx, top.required("control"), "control", ("C", "law", "observer_gain", "sync"))
    control = _read_loop(ctx, control_map.value, "control", n, defaults=None, allow_sync=True)
    sync = None
    if coupling.mode is Mode.COUPLED_CONTROL:
        sync = _read_loop(ctx, control_map.optional("sync", {}), "control.sync", n, defaults=control)
    elif control_map.has("sync"):
        raise ctx.error("control.sync", f"applies only to mode 'coupled_control', not {coupling.mode.value!r}")

    simulation = _read_simulation(ctx, top.optional("simulation", {}), n, sample_time)
    if task is not None and "initial_position" not in (top.optional("simulation", {}) or {}):
        # task modes: by default the plant starts at the centre of the domain, where J is regular
        centre = tuple(0.0 if math.isinf(lo) else (lo + hi) / 2 for lo, hi in task.domain)
        simulation = dataclasses.replace(simulation, initial_position=centre)

    acceptance = _read_acceptance(ctx, top.optional("acceptance", {}), simulation, axes, task is not None, real)
    return Spec(name=name, description=description, sample_time=sample_time, real=real, axes=axes,
                dob_gain=dob, coupling=coupling, control=control, sync=sync, simulation=simulation,
                acceptance=acceptance, source=ctx.source, sha256=sha,
                lines=tuple(sorted(ctx.lines.items())), task=task)


# positions the simulation starts at or tracks: within what every real type (float too) represents
POSITION = {"ge": -1e12, "le": 1e12}
MAX_TASK_AXES = 6       # J(q)^-1 is generated symbolically: a task controller has at most 6 axes
TASK_FUNCTIONS = frozenset(("sin", "cos", "tan", "exp", "log", "sqrt", "atan2", "abs"))


def _read_task(ctx: Ctx, value, axes) -> Task:
    n = len(axes)
    m = Map(ctx, value, "task", ("h", "matrix", "constants", "domain"))
    if n > MAX_TASK_AXES:
        raise ctx.error("axes", f"the task modes support at most {MAX_TASK_AXES} axes, got {n}")
    if m.has("h") == m.has("matrix"):
        raise ctx.error("task", "needs exactly one of h (expressions in the axis names) or matrix (h = matrix q)")
    names = [ax.name for ax in axes]
    for i, name in enumerate(names):
        if name in TASK_FUNCTIONS:
            raise ctx.error(f"axes[{i}].name", f"{name!r} is a function of the task language; rename the axis")
    constants = []
    raw = m.optional("constants", {})
    if not isinstance(raw, dict):
        raise ctx.error("task.constants", f"must be a mapping of names to numbers, got {describe(raw)}")
    for key, val in raw.items():
        path = f"task.constants.{key}"
        identifier(ctx, key, path)
        if key in names or key in TASK_FUNCTIONS:
            raise ctx.error(path, f"{key!r} is already {'an axis name' if key in names else 'a function'}")
        constants.append((key, number(ctx, val, path)))
    h = matrix = None
    if m.has("h"):
        raw_h = m.required("h")
        if not isinstance(raw_h, list) or len(raw_h) != n:
            got = f"{len(raw_h)} entries" if isinstance(raw_h, list) else describe(raw_h)
            raise ctx.error("task.h", f"must be a list of {n} expressions (one task coordinate per axis), got {got}")
        for i, item in enumerate(raw_h):
            if not isinstance(item, str):
                raise ctx.error(f"task.h[{i}]", f"must be an expression string, got {describe(item)}")
        h = tuple(raw_h)
    else:
        if m.has("constants"):
            raise ctx.error("task.constants", "applies only to task.h expressions, not to task.matrix")
        matrix, _ = _read_matrix(ctx, m.required("matrix"), "task.matrix", n)
        if isinstance(m.get("matrix"), str):
            raise ctx.error("task.matrix", "must be an explicit list of rows (h = matrix q)")
    domain = [(-math.inf, math.inf)] * n
    raw_domain = m.optional("domain", {})
    if not isinstance(raw_domain, dict):
        raise ctx.error("task.domain", f"must be a mapping of axis names to [low, high], got {describe(raw_domain)}")
    for key, pair in raw_domain.items():
        path = f"task.domain.{key}"
        if key not in names:
            near = difflib.get_close_matches(str(key), names, n=1, cutoff=0.6)
            raise ctx.error(path, f"{short(str(key))} is not an axis name" + (f"; did you mean {near[0]!r}?" if near else
                                                                           f"; axes: {', '.join(names)}"))
        if not isinstance(pair, list) or len(pair) != 2:
            raise ctx.error(path, f"must be a range [low, high], got {describe(pair)}")
        lo, hi = number(ctx, pair[0], f"{path}[0]", param=True), number(ctx, pair[1], f"{path}[1]", param=True)
        if not lo < hi:
            raise ctx.error(path, f"must be [low, high] with low < high, got [{lo:g}, {hi:g}]")
        domain[names.index(key)] = (lo, hi)
    if h is not None:
        missing = [name for name, (lo, hi) in zip(names, domain) if math.isinf(lo)]
        if missing:
            raise ctx.error(f"task.domain.{missing[0]}", f"is required: the domain must bound every axis where J(q) "
                                                         f"is to be regular; missing: {', '.join(missing)}")
    return Task(h, matrix, tuple(constants), tuple(domain))


def _read_axes(ctx: Ctx, value) -> tuple[Axis, ...]:
    if not isinstance(value, list):
        raise ctx.error("axes", f"must be a list of axes, got {describe(value)}")
    if not 1 <= len(value) <= MAX_AXES:
        raise ctx.error("axes", f"must hold 1 to {MAX_AXES} axes, got {len(value)}")
    axes, seen = [], {}
    for i, item in enumerate(value):
        path = f"axes[{i}]"
        m = Map(ctx, item, path, ("name", "inertia", "torque_limit"))
        name = identifier(ctx, m.required("name"), f"{path}.name")
        if name in seen:
            raise ctx.error(f"{path}.name", f"{name!r} is already the name of axes[{seen[name]}]")
        seen[name] = i
        inertia = number(ctx, m.required("inertia"), f"{path}.inertia", gt=0, param=True)
        limit = m.get("torque_limit")
        if limit is not None:
            limit = number(ctx, limit, f"{path}.torque_limit", gt=0, param=True)
        axes.append(Axis(name, inertia, limit))
    return tuple(axes)


def _read_coupling(ctx: Ctx, value, n: int) -> Coupling:
    m = Map(ctx, value, "coupling", ("mode", "matrix", "alpha", "lambda", "formulation"))
    mode = Mode(choice(ctx, m.required("mode"), "coupling.mode", [x.value for x in Mode]))
    for key, modes in (("matrix", MATRIX_MODES), ("alpha", (Mode.COUPLED_ERROR, Mode.TASK_COUPLED_ERROR)),
                       ("lambda", (Mode.COUPLED_CONTROL,)), ("formulation", (Mode.COUPLED_CONTROL,))):
        if m.has(key) and mode not in modes:
            raise ctx.error(f"coupling.{key}", f"does not apply to mode {mode.value!r} "
                                               f"(only to {', '.join(x.value for x in modes)})")
    matrix = matrix_name = alpha = lam = None
    if mode in MATRIX_MODES:
        matrix, matrix_name = _read_matrix(ctx, m.required("matrix"), "coupling.matrix", n)
    if mode in (Mode.COUPLED_ERROR, Mode.TASK_COUPLED_ERROR):
        alpha = vector(ctx, m.required("alpha"), "coupling.alpha", n, gt=0, param=True)
    formulation = None
    if mode is Mode.COUPLED_CONTROL:
        lam = number(ctx, m.required("lambda"), "coupling.lambda", gt=0, param=True)
        formulation = choice(ctx, m.optional("formulation", "neutral_free"), "coupling.formulation",
                              ("neutral_free", "paper"))
    return Coupling(mode, matrix, matrix_name, alpha, lam, formulation)


def named_matrix(name: str, n: int) -> tuple[tuple[float, ...], ...]:
    """The named constructions: Sylvester `hadamard` (n a power of two), `common_difference`."""
    if name == "hadamard":
        h = [[1.0]]
        while len(h) < n:
            h = [row + row for row in h] + [row + [-x for x in row] for row in h]
        return tuple(tuple(r) for r in h)
    rows = [[1.0] * n]
    for k in range(1, n):
        row = [0.0] * n
        row[k - 1], row[k] = 1.0, -1.0
        rows.append(row)
    return tuple(tuple(r) for r in rows)


def _read_matrix(ctx: Ctx, value, path: str, n: int):
    if isinstance(value, str):
        if value not in NAMED_MATRICES:
            raise ctx.error(path, f"must be one of {', '.join(NAMED_MATRICES)} or an explicit list of {n} rows; "
                                  f"got {short(value)}")
        if value == "hadamard" and n & (n - 1):
            raise ctx.error(path, f"'hadamard' (Sylvester) needs a power-of-two number of axes, got {n}; "
                                  "use 'common_difference' or an explicit matrix")
        return named_matrix(value, n), value
    if not isinstance(value, list):
        raise ctx.error(path, f"must be one of {', '.join(NAMED_MATRICES)} or a list of {n} rows, got {describe(value)}")
    if len(value) != n:
        raise ctx.error(path, f"must have {n} rows (one per axis), got {len(value)}")
    rows = []
    for i, row in enumerate(value):
        if not isinstance(row, list) or len(row) != n:
            got = f"{len(row)} entries" if isinstance(row, list) else describe(row)
            raise ctx.error(f"{path}[{i}]", f"must be a row of {n} numbers, got {got}")
        rows.append(tuple(number(ctx, x, f"{path}[{i}][{j}]", param=True) for j, x in enumerate(row)))
    return tuple(rows), None


def _read_law(ctx: Ctx, value, path: str, n: int) -> ConvergenceLaw:
    if not isinstance(value, dict):
        raise ctx.error(path, f"must be a mapping such as {{type: linear, K: 6.5}}, got {describe(value)}")
    kind = Law(choice(ctx, value.get("type"), f"{path}.type", [x.value for x in Law]))
    keys = {Law.LINEAR: ("type", "K"), Law.SLIDING: ("type", "U", "boundary_layer"),
            Law.FINITE_TIME: ("type", "K", "rho", "boundary_layer")}[kind]
    m = Map(ctx, value, path, keys)
    gain_key = "U" if kind is Law.SLIDING else "K"
    gain = vector(ctx, m.required(gain_key), f"{path}.{gain_key}", n, gt=0, param=True)
    rho = None
    if kind is Law.FINITE_TIME:
        rho = number(ctx, m.required("rho"), f"{path}.rho", gt=0, lt=1)
    layer = None
    if m.get("boundary_layer") is not None:
        layer = vector(ctx, m.get("boundary_layer"), f"{path}.boundary_layer", n, gt=0, param=True)
    return ConvergenceLaw(kind, gain, rho, layer)


def _read_loop(ctx: Ctx, value, path: str, n: int, defaults: Loop | None, allow_sync: bool = False) -> Loop:
    keys = ("C", "law", "observer_gain") + (("sync",) if allow_sync else ())
    m = Map(ctx, value, path, keys)

    def pick(key, reader):
        if m.get(key) is not None or defaults is None:
            return reader(m.required(key))
        return getattr(defaults, key)

    C = pick("C", lambda v: vector(ctx, v, f"{path}.C", n, gt=0, param=True))
    law = pick("law", lambda v: _read_law(ctx, v, f"{path}.law", n))
    gain = pick("observer_gain", lambda v: vector(ctx, v, f"{path}.observer_gain", n, gt=0, param=True))
    return Loop(C, law, gain)


def _read_simulation(ctx: Ctx, value, n: int, ts: float) -> Simulation:
    m = Map(ctx, value, "simulation", ("duration", "plant", "reference", "events", "sensors", "record_interval",
                                        "uncertainty", "initial_position"))
    duration = number(ctx, m.get("duration", 5.0), "simulation.duration", gt=0, le=600)
    if duration / ts > 5e7:
        raise ctx.error("simulation.duration", f"{duration:g} s is {duration / ts:.3g} samples; at most 5e7")
    p = Map(ctx, m.optional("plant", {}), "simulation.plant",
             ("inertia_scale", "viscous", "coulomb", "coupling_stiffness", "load", "step_disturbance"))
    step = None
    if p.get("step_disturbance") is not None:
        s = Map(ctx, p.get("step_disturbance"), "simulation.plant.step_disturbance", ("at", "torque"))
        step = StepDisturbance(number(ctx, s.required("at"), "simulation.plant.step_disturbance.at", ge=0),
                               vector(ctx, s.required("torque"), "simulation.plant.step_disturbance.torque", n))
    plant = Plant(
        inertia_scale=vector(ctx, p.get("inertia_scale", 1.0), "simulation.plant.inertia_scale", n, gt=0),
        viscous=vector(ctx, p.get("viscous", 0.0), "simulation.plant.viscous", n, ge=0),
        coulomb=vector(ctx, p.get("coulomb", 0.0), "simulation.plant.coulomb", n, ge=0),
        coupling_stiffness=number(ctx, p.get("coupling_stiffness", 0.0), "simulation.plant.coupling_stiffness", ge=0),
        load=vector(ctx, p.get("load", 0.0), "simulation.plant.load", n),
        step_disturbance=step)

    r = m.optional("reference", {"type": "constant", "value": 1.0})
    if not isinstance(r, dict):
        raise ctx.error("simulation.reference", f"must be a mapping, got {describe(r)}")
    rtype = choice(ctx, r.get("type"), "simulation.reference.type", ("constant", "sine"))
    if rtype == "constant":
        rm = Map(ctx, r, "simulation.reference", ("type", "value"))
        reference = Reference("constant", vector(ctx, rm.required("value"), "simulation.reference.value", n,
                                                 **POSITION), 0.0)
    else:
        rm = Map(ctx, r, "simulation.reference", ("type", "amplitude", "frequency", "offset", "phase"))
        reference = Reference("sine", vector(ctx, rm.required("amplitude"), "simulation.reference.amplitude", n,
                                                 **POSITION),
                              number(ctx, rm.required("frequency"), "simulation.reference.frequency", gt=0,
                                      lt=0.5 / ts),
                              vector(ctx, rm.optional("offset", 0.0), "simulation.reference.offset", n, **POSITION),
                              vector(ctx, rm.optional("phase", 0.0), "simulation.reference.phase", n))
    events = []
    raw_events = m.optional("events", [])
    if not isinstance(raw_events, list):
        raise ctx.error("simulation.events", f"must be a list of events, got {describe(raw_events)}")
    for i, item in enumerate(raw_events):
        path = f"simulation.events[{i}]"
        e = Map(ctx, item, path, ("at", "axis", "tracking"))
        at = number(ctx, e.required("at"), f"{path}.at", ge=0)
        if at > duration:
            raise ctx.error(f"{path}.at", f"{at:g} s is after the end of the simulation "
                            f"(simulation.duration {duration:g} s): the event would never happen")
        axis = e.required("axis")
        if isinstance(axis, bool) or not isinstance(axis, int) or not 0 <= axis < n:
            raise ctx.error(f"{path}.axis", f"must be an axis index from 0 to {n - 1}, got {short(axis)}")
        events.append(Event(at, axis, choice(ctx, e.required("tracking"), f"{path}.tracking", ("lost", "restored"))))
    events.sort(key=lambda ev: ev.at)
    s = Map(ctx, m.optional("sensors", {}), "simulation.sensors", ("encoder_counts_per_rad", "velocity", "bandwidth"))
    counts = s.get("encoder_counts_per_rad")
    if counts is not None:
        counts = number(ctx, counts, "simulation.sensors.encoder_counts_per_rad", gt=0)
    velocity = choice(ctx, s.get("velocity", "exact"), "simulation.sensors.velocity", ("exact", "filtered_difference"))
    bandwidth = number(ctx, s.get("bandwidth", 2000.0), "simulation.sensors.bandwidth", gt=0)
    if s.has("bandwidth") and velocity != "filtered_difference":
        raise ctx.error("simulation.sensors.bandwidth", "applies only to velocity: filtered_difference")
    default_record = max(ts, min(1e-3, duration / 5000.0))
    record = number(ctx, m.get("record_interval", default_record), "simulation.record_interval", gt=0)
    if record < ts:
        raise ctx.error("simulation.record_interval", f"must be >= sample_time ({ts:g}), got {record:g}")
    if duration / record > 2e6:
        raise ctx.error("simulation.record_interval", "would record more than 2e6 rows; choose a larger interval")
    initial = vector(ctx, m.optional("initial_position", 0.0), "simulation.initial_position", n,
                     **POSITION)
    return Simulation(duration, plant, reference, tuple(events), Sensors(counts, velocity, bandwidth), record,
                      _read_uncertainty(ctx, m.optional("uncertainty", {})), initial)


UNCERTAIN = {"inertia_scale": {"gt": 0}, "viscous": {"ge": 0}, "coulomb": {"ge": 0},
             "coupling_stiffness": {"ge": 0}, "load": {}, "step_torque": {}}


def _read_uncertainty(ctx: Ctx, value) -> Uncertainty:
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
        ranges.append((key, lo, hi))
    seed = m.optional("seed", 1)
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


def _read_acceptance(ctx: Ctx, value, sim: Simulation, axes, task: bool, real: str) -> Acceptance:
    keys = ("settling_time_max", "steady_state_error_max", "sync_error_max", "peak_error_max")
    m = Map(ctx, value, "acceptance", keys)
    vals = [None if m.get(k) is None else number(ctx, m.get(k), f"acceptance.{k}", gt=0) for k in keys]
    acc = Acceptance(*vals)
    # a limit on a figure the simulation never measures would fail every verify: say so now
    if acc.settling_time_max is not None:
        if sim.reference.type != "constant":
            raise ctx.error("acceptance.settling_time_max", "the settling time is measured only for a constant "
                            f"reference, and simulation.reference.type is {sim.reference.type!r}")
        start = sim.initial_position or (0.0,) * len(axes)
        # the controller sees q and ref in its real type, q through the encoder if there is one: the
        # settling band, a fraction of the initial error it sees, must be at least the spacing of that
        # type's numbers there and one encoder count (in a float build a start and a reference that
        # round to the same float leave no error at all)
        as_real = _to_float32 if real == "float" else float
        count = 1.0 / sim.sensors.encoder_counts_per_rad if sim.sensors.encoder_counts_per_rad else 0.0
        for k, (ax, r, q0) in enumerate(zip(axes, sim.reference.value, start)):
            if task:                         # task modes: e(0) = h(q0) - ref, known only after design
                continue
            where = f"(simulation.reference.value[{k}])"
            if r == q0:
                raise ctx.error("acceptance.settling_time_max", f"axis {ax.name} starts at its reference "
                                f"({r:g}): with no initial error there is no settling time to measure {where}")
            band = SETTLING_BAND * abs(as_real(r) - as_real(q0))
            spacing = _resolution(max(abs(r), abs(q0)), real)
            if band < max(spacing, count):
                what = (f"one encoder count ({count:.3g} rad)" if count > spacing else
                        f"the spacing of {real} numbers there ({spacing:.3g} rad)")
                raise ctx.error("acceptance.settling_time_max", f"axis {ax.name} starts {abs(r - q0):.3g} rad "
                                f"from its reference {r!r}: the settling band, {SETTLING_BAND:.0%} of the "
                                f"initial error the controller sees, is {band:.3g} rad, finer than {what}, "
                                f"so it cannot be measured {where}")
    if acc.peak_error_max is not None and not sim.events:
        raise ctx.error("acceptance.peak_error_max", "the peak error is measured after the first event, and "
                        "simulation.events is empty")
    return acc
