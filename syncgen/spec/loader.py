"""Spec format v1: YAML in, a frozen, fully checked `Spec` out.

Every check names the YAML path (and line) of the value it rejects. The meaning, units, range
and default of every key are documented in docs/spec.md; DESIGN.md's keys are a contract.
A spec is checked against the published JSON Schema (schema.py, `syncgen schema`) first, then read
and checked for its semantics here; both report YAML paths. The `simulation` and `acceptance`
sections (the validation scenario and its limits) are read by scenario.py.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import math
from pathlib import Path

from ..errors import SpecError
from .model import (MATRIX_MODES, NAMED_MATRICES, TASK_MODES, Acceptance, Axis,  # noqa: F401
                    ConvergenceLaw, Coupling, Event, Law, Loop, Mode, Plant, Reference, Sensors, Simulation, Spec,
                    StepDisturbance, Task, Uncertainty)   # the model, re-exported: syncgen.spec.Mode etc. keep working
from .reader import Ctx, Map, choice, describe, identifier, number, short, vector
from .scenario import read_acceptance, read_simulation
from .yamlload import MAX_BYTES, load_yaml

__all__ = ["FORMAT_VERSION", "MAX_AXES", "load", "loads", "named_matrix", "schema_problem",
           # the model, re-exported
           "MATRIX_MODES", "NAMED_MATRICES", "TASK_MODES", "Acceptance", "Axis", "ConvergenceLaw", "Coupling",
           "Event", "Law", "Loop", "Mode", "Plant", "Reference", "Sensors", "Simulation", "Spec",
           "StepDisturbance", "Task", "Uncertainty"]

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

    simulation = read_simulation(ctx, top.optional("simulation", {}), n, sample_time)
    if task is not None and "initial_position" not in (top.optional("simulation", {}) or {}):
        # task modes: by default the plant starts at the centre of the domain, where J is regular
        centre = tuple(0.0 if math.isinf(lo) else (lo + hi) / 2 for lo, hi in task.domain)
        simulation = dataclasses.replace(simulation, initial_position=centre)

    acceptance = read_acceptance(ctx, top.optional("acceptance", {}), simulation, axes, task is not None, real)
    return Spec(name=name, description=description, sample_time=sample_time, real=real, axes=axes,
                dob_gain=dob, coupling=coupling, control=control, sync=sync, simulation=simulation,
                acceptance=acceptance, source=ctx.source, sha256=sha,
                lines=tuple(sorted(ctx.lines.items())), task=task)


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
