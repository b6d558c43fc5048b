"""The `task` section of spec format v1 (the task modes): h(q) as expressions in the axis names or
h = matrix q, its constants, the domain where J(q) must be regular, and the optional names and
units of the task coordinates (labels only: docs/spec.md). loader.py calls `read_task`.
"""

from __future__ import annotations

import difflib
import math

from .matrix import read_matrix
from .model import Task, TaskCoordinate
from .reader import Ctx, Map, describe, identifier, number, short

MAX_TASK_AXES = 6       # J(q)^-1 is generated symbolically: a task controller has at most 6 axes
TASK_FUNCTIONS = frozenset(("sin", "cos", "tan", "exp", "log", "sqrt", "atan2", "abs"))
MAX_EXPRESSION = 2000   # characters of one h_k (schema.py says the same)
MAX_UNIT = 16           # characters of a coordinate's unit
UNIT_PUNCTUATION = frozenset(" /^*.·()%°_-+")


def read_task(ctx: Ctx, value, axes) -> Task:
    n = len(axes)
    m = Map(ctx, value, "task", ("h", "matrix", "constants", "domain", "coordinates"))
    if n > MAX_TASK_AXES:
        raise ctx.error("axes", f"the task modes support at most {MAX_TASK_AXES} axes, got {n}")
    if m.has("h") == m.has("matrix"):
        raise ctx.error("task", "needs exactly one of h (expressions in the axis names) or matrix (h = matrix q)")
    names = [ax.name for ax in axes]
    for i, name in enumerate(names):
        if name in TASK_FUNCTIONS:
            raise ctx.error(f"axes[{i}].name", f"{name!r} is a function of the task language; rename the axis")
    constants = _read_constants(ctx, m.get("constants", {}), names)
    h = matrix = None
    if m.has("h"):
        raw_h = m.required("h")
        if not isinstance(raw_h, list) or len(raw_h) != n:
            got = f"{len(raw_h)} entries" if isinstance(raw_h, list) else describe(raw_h)
            raise ctx.error("task.h", f"must be a list of {n} expressions (one task coordinate per axis), got {got}")
        for i, item in enumerate(raw_h):
            if not isinstance(item, str):
                raise ctx.error(f"task.h[{i}]", f"must be an expression string, got {describe(item)}")
            if len(item) > MAX_EXPRESSION:
                raise ctx.error(f"task.h[{i}]", f"must be at most {MAX_EXPRESSION} characters, got {len(item)} "
                                                f"({short(item)})")
        h = tuple(raw_h)
    else:
        if m.has("constants"):
            raise ctx.error("task.constants", "applies only to task.h expressions, not to task.matrix")
        if isinstance(m.get("matrix"), str):
            raise ctx.error("task.matrix", "must be an explicit list of rows (h = matrix q)")
        matrix, _ = read_matrix(ctx, m.required("matrix"), "task.matrix", n)
    domain = _read_domain(ctx, m.get("domain", {}), names, h is not None)
    coordinates = _read_coordinates(ctx, m.get("coordinates", None), n)
    return Task(h, matrix, tuple(constants), tuple(domain), coordinates)


def _read_constants(ctx: Ctx, raw, names) -> list[tuple[str, float]]:
    if not isinstance(raw, dict):
        raise ctx.error("task.constants", f"must be a mapping of names to numbers, got {describe(raw)}")
    constants = []
    for key, val in raw.items():
        path = f"task.constants.{key}"
        identifier(ctx, key, path)
        if key in names or key in TASK_FUNCTIONS:
            raise ctx.error(path, f"{key!r} is already {'an axis name' if key in names else 'a function'}")
        if val is None:                 # null: as if the constant were not given
            continue
        # inlined into the generated step as literals: the magnitude rule of controller parameters
        constants.append((key, number(ctx, val, path, param=True)))
    return constants


def _read_domain(ctx: Ctx, raw, names, expressions: bool) -> list[tuple[float, float]]:
    n = len(names)
    domain = [(-math.inf, math.inf)] * n
    if not isinstance(raw, dict):
        raise ctx.error("task.domain", f"must be a mapping of axis names to [low, high], got {describe(raw)}")
    for key, pair in raw.items():
        path = f"task.domain.{key}"
        if key not in names:
            near = difflib.get_close_matches(str(key), names, n=1, cutoff=0.6)
            raise ctx.error(path, f"{short(str(key))} is not an axis name" + (f"; did you mean {near[0]!r}?" if near else
                                                                           f"; axes: {', '.join(names)}"))
        if pair is None:                # null: as if the entry were not given
            continue
        if not isinstance(pair, list) or len(pair) != 2:
            raise ctx.error(path, f"must be a range [low, high], got {describe(pair)}")
        lo, hi = number(ctx, pair[0], f"{path}[0]", param=True), number(ctx, pair[1], f"{path}[1]", param=True)
        if not lo < hi:
            raise ctx.error(path, f"must be [low, high] with low < high, got [{lo:g}, {hi:g}]")
        domain[names.index(key)] = (lo, hi)
    if expressions:
        missing = [name for name, (lo, hi) in zip(names, domain) if math.isinf(lo)]
        if missing:
            raise ctx.error(f"task.domain.{missing[0]}", f"is required: the domain must bound every axis where J(q) "
                                                         f"is to be regular; missing: {', '.join(missing)}")
    return domain


def _read_coordinates(ctx: Ctx, raw, n: int) -> tuple[TaskCoordinate, ...]:
    """`task.coordinates`: one entry per task coordinate, a name or {name, unit}; labels only."""
    if raw is None:
        return ()
    if not isinstance(raw, list) or len(raw) != n:
        got = f"{len(raw)} entries" if isinstance(raw, list) else describe(raw)
        raise ctx.error("task.coordinates", f"must be a list of {n} coordinates (one per task coordinate, "
                                            f"a name or {{name, unit}}), got {got}")
    coordinates, seen = [], {}
    for i, item in enumerate(raw):
        path = f"task.coordinates[{i}]"
        unit = ""
        if isinstance(item, dict):
            c = Map(ctx, item, path, ("name", "unit"))
            name = identifier(ctx, c.required("name"), f"{path}.name")
            unit = _unit(ctx, c.get("unit", ""), f"{path}.unit")
        else:
            name = identifier(ctx, item, path)
        if name in seen:
            raise ctx.error(path, f"{name!r} is already the name of task.coordinates[{seen[name]}]")
        seen[name] = i
        coordinates.append(TaskCoordinate(name, unit))
    return tuple(coordinates)


def _unit(ctx: Ctx, value, path: str) -> str:
    """A unit's text: short, letters, digits and the punctuation of units (m, rad, m/s^2, N m, °, µm);
    nothing that could end a C comment or a CSV field or drive a terminal."""
    if not isinstance(value, str):
        raise ctx.error(path, f"must be text such as m or rad, got {describe(value)}")
    if len(value) > MAX_UNIT:
        raise ctx.error(path, f"must be at most {MAX_UNIT} characters, got {len(value)} ({short(value)})")
    bad = next((ch for ch in value if not (ch.isalnum() or ch in UNIT_PUNCTUATION)), None)
    if bad is not None:
        raise ctx.error(path, f"may hold only letters, digits, spaces and {''.join(sorted(UNIT_PUNCTUATION - {' '}))}; "
                              f"got {bad!r} in {short(value)}")
    if "/*" in value or "*/" in value or "//" in value or value != value.strip():
        raise ctx.error(path, f"must not contain /*, */ or // or start or end with a space, got {short(value)}")
    return value
