"""Spec format v1: YAML in, a frozen, fully checked `Spec` out.

Every check names the YAML path (and line) of the value it rejects. The meaning, units, range
and default of every key are documented in docs/spec.md; DESIGN.md's keys are a contract.
A spec is checked against the published JSON Schema (schema.py, `syncgen schema`) first, then read
and checked for its semantics here; both report YAML paths. A null value is an absent key. The
`simulation` and `acceptance` sections (the validation scenario and its limits) are read by
scenario.py, `sensors` (encoder counts and the velocity estimator) by sensors.py, `supervision` (the
limits the generated step watches) by supervision.py, `task` by task.py,
matrices by matrix.py; names.py lists the names a controller may
not take (standard headers, CMake's reserved targets).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import stat
from pathlib import Path

from ..errors import SpecError
from .model import (MATRIX_MODES, NAMED_MATRICES, TASK_MODES, Acceptance, Axis,  # noqa: F401
                    ConvergenceLaw, Coupling, Event, Law, Loop, Mode, Plant, Reference, Sensors, Simulation, Spec,
                    StepDisturbance, Task, Uncertainty)   # the model, re-exported: syncgen.spec.Mode etc. keep working
from .model import ImplicitLaw
from .matrix import named_matrix, read_matrix
from .names import reserved_name
from .reader import IDENT, Ctx, Map, choice, describe, identifier, number, prefix_hint, short, vector
from .gains import read_sweep
from .scenario import read_acceptance, read_simulation
from .sensors import read_sensors
from .supervision import read_supervision
from .schemamsg import schema_message
from .task import read_task
from .dynamics import check_plant_keys, read_dynamics
from .yamlload import MAX_BYTES, load_yaml

__all__ = ["FORMAT_VERSION", "MAX_AXES", "load", "loads", "named_matrix", "schema_problem",
           # the model, re-exported
           "MATRIX_MODES", "NAMED_MATRICES", "TASK_MODES", "Acceptance", "Axis", "ConvergenceLaw", "Coupling",
           "Event", "Law", "Loop", "Mode", "Plant", "Reference", "Sensors", "Simulation", "Spec",
           "StepDisturbance", "Task", "Uncertainty"]

FORMAT_VERSION = 1
MIN_SAMPLE_TIME = 1.0e-7      # s: 10 MHz, so <NAME>_SAMPLE_TIME_NS is never 0
MAX_AXES = 256


def load(path: str | Path) -> Spec:
    """Read and validate the spec file at `path`."""
    path = Path(path)
    return loads(_read_regular_file(path), source=str(path))


def _read_regular_file(path: Path) -> bytes:
    """The bytes of the regular file at `path`, at most MAX_BYTES + 1 of them.

    Anything else (a FIFO, a device, a socket, a folder) is refused before it is read: opening a FIFO
    for reading blocks until a writer comes, reading /dev/zero or a terminal never ends. `stat` first
    refuses those without opening them (opening some devices has side effects); but the path may be
    replaced between that stat and the open, so the open itself uses O_NONBLOCK (opening a FIFO
    returns at once) and O_NOCTTY (a terminal does not become ours), and `fstat` of the descriptor
    decides: it describes the very object that was opened, so there is no race.
    """
    def refuse(what: str) -> SpecError:
        return SpecError(f"cannot read the spec: it is {what}, not a regular file", source=str(path))

    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            raise refuse(_kind(os.stat(path).st_mode))
        flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
        fd = os.open(path, flags)
    except OSError as exc:
        raise SpecError(f"cannot read the spec: {exc.strerror}", source=str(path)) from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise refuse(_kind(mode))
        with os.fdopen(fd, "rb", closefd=True) as f:
            fd = -1
            data = f.read(MAX_BYTES + 1)    # bounded: a regular file may still be huge
    except OSError as exc:
        raise SpecError(f"cannot read the spec: {exc.strerror}", source=str(path)) from None
    finally:
        if fd >= 0:
            os.close(fd)
    if len(data) > MAX_BYTES:
        raise SpecError(f"file is more than {MAX_BYTES} bytes; a spec may be at most {MAX_BYTES}", source=str(path))
    return data


def _kind(mode: int) -> str:
    for test, what in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return what
    return "not a regular file"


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
    # not jsonschema's own text: it repeats the whole offending value (a 400 kB expression, say)
    return path or "(document)", f"does not match the spec schema: {schema_message(error)}"


def _read_spec(ctx: Ctx, tree, sha: str) -> Spec:
    top = Map(ctx, tree, "", ("syncgen", "name", "description", "sample_time", "real", "axes",
                               "disturbance_observer", "coupling", "task", "control", "sensors",
                               "supervision", "simulation", "acceptance", "sweep"))
    version = top.required("syncgen")
    if isinstance(version, bool) or version != FORMAT_VERSION:
        raise ctx.error("syncgen", f"spec format version {short(version)} is not known to this syncgen "
                                   f"(it reads version {FORMAT_VERSION})")
    raw_name = top.required("name")
    # before the keyword check: `math` and `assert` are refused as the headers they would shadow
    reserved = reserved_name(raw_name) if isinstance(raw_name, str) and IDENT.fullmatch(raw_name) else None
    if reserved is not None:
        raise ctx.error("name", reserved)
    name = identifier(ctx, raw_name, "name")
    description = top.get("description", "")
    if not isinstance(description, str):
        raise ctx.error("description", f"must be text, got {describe(description)}")
    if len(description) > 4000:
        raise ctx.error("description", "must be at most 4000 characters")
    sample_time = number(ctx, top.required("sample_time"), "sample_time", gt=0, le=1.0, param=True,
                         hint=prefix_hint("seconds", 1e-12, 1.0, ((1e-6, "u"), (1e-3, "m"), (1e-9, "n")), ratio=1.0))
    if sample_time < MIN_SAMPLE_TIME:
        raise ctx.error("sample_time", f"must be >= {MIN_SAMPLE_TIME:g} s (a 10 MHz loop; no motion controller "
                        f"samples faster, and the period macros count whole nanoseconds), got {sample_time:g}")
    real = choice(ctx, top.get("real", "double"), "real", ("double", "float"))

    axes = _read_axes(ctx, top.required("axes"))
    n = len(axes)
    dob = None
    if top.has("disturbance_observer"):
        m = Map(ctx, top.get("disturbance_observer"), "disturbance_observer", ("gain",))
        dob = vector(ctx, m.required("gain"), "disturbance_observer.gain", n, gt=0, param=True)

    coupling = _read_coupling(ctx, top.required("coupling"), n)
    task = None
    if coupling.mode in TASK_MODES:
        task = read_task(ctx, top.required("task"), axes)
        _check_difference_units(ctx, coupling, task)
    elif top.has("task"):
        raise ctx.error("task", f"applies only to the task modes, not to mode {coupling.mode.value!r}")

    control_map = Map(ctx, top.required("control"), "control", ("C", "law", "observer_gain", "sync"))
    control = _read_loop(ctx, control_map.value, "control", n, defaults=None, allow_sync=True)
    sync = None
    if coupling.mode is Mode.COUPLED_CONTROL:
        sync = _read_loop(ctx, control_map.get("sync", {}), "control.sync", n, defaults=control)
    elif control_map.has("sync"):
        raise ctx.error("control.sync", f"applies only to mode 'coupled_control', not {coupling.mode.value!r}")

    # before acceptance: its counts bound the settling band, and some limits are measured only with it
    sensors = read_sensors(ctx, top.get("sensors"), axes, sample_time) if top.has("sensors") else None
    supervision = (read_supervision(ctx, top.get("supervision"), axes, coupling.mode, sample_time, sensors)
                   if top.has("supervision") else None)
    simulation = read_simulation(ctx, top.get("simulation", {}), n, sample_time, tuple(ax.inertia for ax in axes),
                                 sensors)
    if task is not None and (top.get("simulation", {}) or {}).get("initial_position") is None:
        # task modes: by default the plant starts at the centre of the domain, where J is regular
        centre = tuple(0.0 if math.isinf(lo) else (lo + hi) / 2 for lo, hi in task.domain)
        simulation = dataclasses.replace(simulation, initial_position=centre)

    simulation = _with_dynamics(ctx, top.get("simulation", {}) or {}, simulation, axes, task)
    acceptance = read_acceptance(ctx, top.get("acceptance", {}), simulation, axes, task is not None, real,
                                 sensors, synchronizes=coupling.mode is not Mode.TASK,
                                 redundant=coupling.mode is Mode.COUPLED_CONTROL, supervision=supervision)
    spec = Spec(name=name, description=description, sample_time=sample_time, real=real, axes=axes,
                dob_gain=dob, coupling=coupling, control=control, sync=sync, simulation=simulation,
                acceptance=acceptance, source=ctx.source, sha256=sha,
                lines=tuple(sorted(ctx.lines.items())), task=task, sensors=sensors, supervision=supervision)
    sweep = read_sweep(ctx, top.get("sweep"), spec)     # needs the spec: which gains it has
    return spec if sweep is None else dataclasses.replace(spec, sweep=sweep)


def _read_axes(ctx: Ctx, value) -> tuple[Axis, ...]:
    if not isinstance(value, list):
        raise ctx.error("axes", f"must be a list of axes, got {describe(value)}")
    if not 1 <= len(value) <= MAX_AXES:
        raise ctx.error("axes", f"must hold 1 to {MAX_AXES} axes, got {len(value)}")
    axes, seen = [], {}
    for i, item in enumerate(value):
        path = f"axes[{i}]"
        m = Map(ctx, item, path, ("name", "inertia", "torque_limit", "motion"))
        name = identifier(ctx, m.required("name"), f"{path}.name")
        if name in seen:
            raise ctx.error(f"{path}.name", f"{name!r} is already the name of axes[{seen[name]}]")
        seen[name] = i
        inertia = number(ctx, m.required("inertia"), f"{path}.inertia", gt=0, param=True)
        limit = m.get("torque_limit")
        if limit is not None:
            limit = number(ctx, limit, f"{path}.torque_limit", gt=0, param=True)
        motion = choice(ctx, m.get("motion", "rotary"), f"{path}.motion", ("rotary", "linear"))
        axes.append(Axis(name, inertia, limit, motion))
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
        matrix, matrix_name = read_matrix(ctx, m.required("matrix"), "coupling.matrix", n)
    if mode in (Mode.COUPLED_ERROR, Mode.TASK_COUPLED_ERROR):
        alpha = vector(ctx, m.required("alpha"), "coupling.alpha", n, gt=0, param=True)
    formulation = None
    if mode is Mode.COUPLED_CONTROL:
        lam = number(ctx, m.required("lambda"), "coupling.lambda", gt=0, param=True)
        formulation = choice(ctx, m.get("formulation", "neutral_free"), "coupling.formulation",
                              ("neutral_free", "paper"))
    return Coupling(mode, matrix, matrix_name, alpha, lam, formulation)


def _read_law(ctx: Ctx, value, path: str, n: int) -> ConvergenceLaw:
    if not isinstance(value, dict):
        raise ctx.error(path, f"must be a mapping such as {{type: linear, K: 6.5}}, got {describe(value)}")
    kind = Law(choice(ctx, value.get("type"), f"{path}.type", [x.value for x in Law]))
    keys = {Law.LINEAR: ("type", "K"), Law.SLIDING: ("type", "U", "boundary_layer", "discretization", "compensation"),
            Law.FINITE_TIME: ("type", "K", "rho", "boundary_layer", "discretization")}[kind]
    m = Map(ctx, value, path, keys, null_ok=("K", "U", "rho", "boundary_layer", "discretization", "compensation"))
    gain_key = "U" if kind is Law.SLIDING else "K"
    gain = vector(ctx, m.required(gain_key), f"{path}.{gain_key}", n, gt=0, param=True)
    rho = None
    if kind is Law.FINITE_TIME:
        rho = number(ctx, m.required("rho"), f"{path}.rho", gt=0, lt=1, hint=_percent_hint)
    layer = None
    if m.get("boundary_layer") is not None:
        layer = vector(ctx, m.get("boundary_layer"), f"{path}.boundary_layer", n, gt=0, param=True)
    if _read_discretization(ctx, m, f"{path}.discretization", kind) == "implicit":
        return ImplicitLaw(kind, gain, rho, layer, compensation=choice(
            ctx, m.get("compensation", "observer"), f"{path}.compensation", ("observer", "one_sample")))
    if m.get("compensation") is not None:
        raise ctx.error(f"{path}.compensation", "applies only to discretization: implicit (the explicit law "
                                                "has no one-step prediction of sigma to compensate in)")
    return ConvergenceLaw(kind, gain, rho, layer)


def _read_discretization(ctx: Ctx, m: Map, path: str, kind: Law) -> str:
    """`explicit` (the default) or `implicit`; the implicit finite-time law is not implemented
    (docs/derivation.md, "Implicit sliding mode")."""
    value = choice(ctx, m.get("discretization", "explicit"), path, ("explicit", "implicit"))
    if value == "implicit" and kind is Law.FINITE_TIME:
        raise ctx.error(path, "implicit is implemented for the sliding law only: the implicit finite-time law "
                              "solves s + beta K |s|^rho sign(s) = sigma for s at every step, in closed form "
                              "only for rho = 1/2; use type: sliding with discretization: implicit, or "
                              "discretization: explicit")
    return value


def _percent_hint(rho: float) -> str | None:
    """rho written as a percentage (50 for 0.5)."""
    return f"rho is a fraction, not a percentage; did you mean {rho / 100:g}?" if 1 < rho < 100 else None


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


def _check_difference_units(ctx: Ctx, coupling: Coupling, task: Task) -> None:
    """A sync component (a row of T with entries of both signs) is a difference of task coordinates:
    they must share a unit, or its synchronization error would subtract metres from radians."""
    if coupling.matrix is None or not task.coordinates:
        return
    for j, row in enumerate(coupling.matrix):
        if not (any(v > 0 for v in row) and any(v < 0 for v in row)):
            continue
        units = {task.coordinates[k].unit for k, v in enumerate(row) if v != 0}
        if len(units) > 1:
            names = ", ".join(f"{task.coordinates[k].name} [{task.coordinates[k].unit or '-'}]"
                              for k, v in enumerate(row) if v != 0)
            raise ctx.error("task.coordinates", f"row {j} of coupling.matrix is a difference of {names}: "
                            "task coordinates of different units; synchronize only coordinates of one unit")


def _with_dynamics(ctx: Ctx, raw_sim, simulation, axes, task):
    """`simulation.plant.dynamics` (spec/dynamics.py): read with the axes and the task, into the Plant."""
    plant = raw_sim.get("plant") if isinstance(raw_sim, dict) else None
    if not isinstance(plant, dict) or plant.get("dynamics") is None:
        return simulation
    dyn = read_dynamics(ctx, plant["dynamics"], axes, task)
    if simulation.plant.any_compliant:
        raise ctx.error("simulation.plant.dynamics", "not with compliant drives (simulation.plant.load_inertia): "
                                                     "the rigid-body model is the links' alone; use one or the other")
    check_plant_keys(ctx, plant, raw_sim.get("uncertainty"), dyn)
    return dataclasses.replace(simulation, plant=dataclasses.replace(simulation.plant, dynamics=dyn))
