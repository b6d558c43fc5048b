"""`simulation.plant.dynamics` of spec format v1: the validation plant as a rigid-body system
M(q) q'' + C(q, dq) dq + g(q) = tau - friction - load, given by its mass matrix M(q) and its potential
energy V(q) in the task language (the expressions of `task.h`), with named constants of its own.

This module only reads and checks the text (shapes, lengths, names): the expressions are parsed, and
Coriolis and gravity derived, by `syncgen.synthesis.dynamics` (CasADi), which also checks that M is
symmetric and positive definite over `task.domain`. The loader's hook (in scenario._read_plant, which
accepts the key "dynamics"):

    dynamics = read_dynamics(ctx, p.get("dynamics"), axes, task) if p.has("dynamics") else None
    check_plant_keys(ctx, value, uncertainty_value, dynamics)   # inertia_scale has no meaning with it
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .reader import Ctx, Map, describe, identifier, number, short

PATH = "simulation.plant.dynamics"
MAX_DYNAMICS_EXPRESSION = 2000   # characters of one entry of M or of V, as for task.h
# the task language's functions (task.TASK_FUNCTIONS): a constant may not take their names
FUNCTIONS = frozenset(("sin", "cos", "tan", "exp", "log", "sqrt", "atan2", "abs"))

# the JSON Schema of the section, for schema.py's `simulation.plant.properties` ("dynamics": SCHEMA)
EXPRESSION = {"oneOf": [{"type": "string", "maxLength": MAX_DYNAMICS_EXPRESSION}, {"type": "number"}]}
SCHEMA = {
    "type": "object", "additionalProperties": False, "required": ["mass_matrix"],
    "description": "the plant as a rigid-body system M(q) q'' + C(q, dq) dq + g(q) = tau - friction - load "
                   "(task modes; C and g = dV/dq derived by automatic differentiation)",
    "properties": {
        "mass_matrix": {"type": "array", "minItems": 1, "maxItems": 6, "description": "M(q), n rows of n expressions",
                        "items": {"type": "array", "minItems": 1, "maxItems": 6, "items": EXPRESSION}},
        "potential": {**EXPRESSION, "description": "V(q), J (default 0: no gravity)"},
        "constants": {"type": "object", "additionalProperties": {"type": "number"},
                      "description": "named numbers used in mass_matrix and potential, besides task.constants"}}}


@dataclass(frozen=True)
class Dynamics:
    """The true plant's rigid-body dynamics: M(q) (n x n expressions in the axis names), V(q) (one
    expression), and every constant they may use: the section's own and `task.constants`, merged."""
    mass_matrix: tuple[tuple[str, ...], ...]
    potential: str                                 # "0": no potential energy (no gravity)
    constants: tuple[tuple[str, float], ...]       # the section's own first, then task.constants


def read_dynamics(ctx: Ctx, value, axes, task) -> Dynamics:
    """Read `simulation.plant.dynamics` (`value`, not null) for the axes `axes` and the spec's `task`
    (None outside the task modes: refused, as M(q) is checked over task.domain)."""
    n = len(axes)
    m = Map(ctx, value, PATH, ("mass_matrix", "potential", "constants"))
    if task is None:
        raise ctx.error(PATH, "applies only to the task modes (M(q) is checked over task.domain, and the task "
                              "modes' disturbance observer is what rejects C(q, dq) dq and g(q))")
    names = [ax.name for ax in axes]
    unbounded = [name for name, (lo, hi) in zip(names, task.domain) if math.isinf(lo) or math.isinf(hi)]
    if unbounded:
        raise ctx.error(f"task.domain.{unbounded[0]}", f"is required with {PATH}: M(q) must be positive definite "
                                                       f"over a bounded domain; missing: {', '.join(unbounded)}")
    constants = _read_constants(ctx, m.get("constants", {}), names, dict(task.constants))
    raw = m.required("mass_matrix")
    if not isinstance(raw, list) or len(raw) != n:
        got = f"{len(raw)} rows" if isinstance(raw, list) else describe(raw)
        raise ctx.error(f"{PATH}.mass_matrix", f"must be {n} rows of {n} expressions (M(q) is n x n, "
                                               f"n = {n} axes), got {got}")
    rows = []
    for i, row in enumerate(raw):
        path = f"{PATH}.mass_matrix[{i}]"
        if not isinstance(row, list) or len(row) != n:
            got = f"{len(row)} entries" if isinstance(row, list) else describe(row)
            raise ctx.error(path, f"must be a row of {n} expressions, got {got}")
        rows.append(tuple(_expression(ctx, item, f"{path}[{j}]") for j, item in enumerate(row)))
    potential = _expression(ctx, m.get("potential", 0), f"{PATH}.potential")
    return Dynamics(tuple(rows), potential, tuple(constants) + tuple(task.constants))


def check_plant_keys(ctx: Ctx, plant, uncertainty, dynamics: Dynamics | None) -> None:
    """With dynamics, M(q) is the true inertia: `simulation.plant.inertia_scale` (and its sweep range
    `simulation.uncertainty.inertia_scale`) would mean nothing, so both are refused. `plant` and
    `uncertainty` are the raw mappings (or None)."""
    if dynamics is None:
        return
    for section, where in ((plant, "simulation.plant"), (uncertainty, "simulation.uncertainty")):
        if isinstance(section, dict) and section.get("inertia_scale") is not None:
            raise ctx.error(f"{where}.inertia_scale", f"has no meaning with {PATH}: the mass matrix M(q) is the "
                                                      "true inertia; change the masses in its constants instead")


def _read_constants(ctx: Ctx, raw, names: list[str], task_constants: dict[str, float]) -> list[tuple[str, float]]:
    if not isinstance(raw, dict):
        raise ctx.error(f"{PATH}.constants", f"must be a mapping of names to numbers, got {describe(raw)}")
    constants = []
    for key, val in raw.items():
        path = f"{PATH}.constants.{key}"
        identifier(ctx, key, path)
        if key in names or key in FUNCTIONS:
            raise ctx.error(path, f"{key!r} is already {'an axis name' if key in names else 'a function'}")
        if key in task_constants:
            raise ctx.error(path, f"{key!r} is already task.constants.{key} (= {task_constants[key]:g}); the "
                                  "dynamics use task.constants as they are: remove it here, or rename it")
        if val is None:                 # null: as if the constant were not given
            continue
        constants.append((key, number(ctx, val, path, param=True)))
    return constants


def _expression(ctx: Ctx, item, path: str) -> str:
    """One entry: an expression string, or a number (kept as its exact decimal text)."""
    if isinstance(item, (int, float)) and not isinstance(item, bool):
        return repr(number(ctx, item, path))
    if not isinstance(item, str):
        raise ctx.error(path, f"must be an expression string or a number, got {describe(item)}")
    if len(item) > MAX_DYNAMICS_EXPRESSION:
        raise ctx.error(path, f"must be at most {MAX_DYNAMICS_EXPRESSION} characters, got {len(item)} "
                              f"({short(item)})")
    return item

