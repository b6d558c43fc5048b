"""The `sweep` section of spec format v1: ranges of the design's gains for `verify --sweep N` and the
pass/fail map of `verify --plot DIR` (docs/spec.md, "sweep").

A range is a pair of factors on the spec's own value of that gain (every axis by the same factor),
so a per-axis gain keeps its shape and the nominal design sits at factor 1. This module also knows
which gains a spec has (`gain_keys`), their units, and makes the spec of a design point
(`with_gains`); it reads no YAML beyond the section and needs no CasADi.
"""

from __future__ import annotations

import dataclasses

from .model import DesignSweep, Law, Spec
from .schema import GAIN_KEYS
from .reader import PARAM_RANGE, Ctx, Map, describe, number, short

GRID_DEFAULT = 8
GRID_MAX = 32


def gain_keys(spec: Spec) -> dict[str, str]:
    """The gains `sweep.gains` may vary in this spec, each with its unit."""
    keys: dict[str, str] = {}
    if spec.dob_gain is not None:
        keys["disturbance_observer.gain"] = "1/s"
    for path, loop in (("control", spec.control), ("control.sync", spec.sync)):
        if loop is None:
            continue
        keys[f"{path}.C"] = "1/s"
        if loop.law.type is Law.SLIDING:
            keys[f"{path}.law.U"] = "rad/s^2"
        else:
            keys[f"{path}.law.K"] = "1/s" if loop.law.type is Law.LINEAR else ""
        keys[f"{path}.observer_gain"] = "1/s"
    if spec.coupling.alpha is not None:
        keys["coupling.alpha"] = ""
    if spec.coupling.lam is not None:
        keys["coupling.lambda"] = ""
    if spec.sensors is not None:
        keys["sensors.estimator.bandwidth"] = "rad/s"
    return keys


def nominal(spec: Spec, key: str) -> tuple[float, ...]:
    """The spec's value of gain `key` (one entry per axis; one entry for coupling.lambda)."""
    if key == "disturbance_observer.gain":
        return spec.dob_gain
    if key == "coupling.alpha":
        return spec.coupling.alpha
    if key == "coupling.lambda":
        return (spec.coupling.lam,)
    if key == "sensors.estimator.bandwidth":
        return spec.sensors.bandwidth
    loop = spec.sync if key.startswith("control.sync.") else spec.control
    field = key.rsplit(".", 1)[1]
    return loop.law.gain if field in ("K", "U") else getattr(loop, field)


def with_gains(spec: Spec, factors: dict[str, float]) -> Spec:
    """`spec` with each gain of `factors` multiplied by its factor (every axis alike)."""
    for key, f in factors.items():
        scaled = tuple(v * f for v in nominal(spec, key))
        if key == "disturbance_observer.gain":
            spec = dataclasses.replace(spec, dob_gain=scaled)
        elif key == "coupling.alpha":
            spec = dataclasses.replace(spec, coupling=dataclasses.replace(spec.coupling, alpha=scaled))
        elif key == "coupling.lambda":
            spec = dataclasses.replace(spec, coupling=dataclasses.replace(spec.coupling, lam=scaled[0]))
        elif key == "sensors.estimator.bandwidth":
            spec = dataclasses.replace(spec, sensors=dataclasses.replace(spec.sensors, bandwidth=scaled))
        else:
            which = "sync" if key.startswith("control.sync.") else "control"
            loop, field = getattr(spec, which), key.rsplit(".", 1)[1]
            if field in ("K", "U"):
                loop = dataclasses.replace(loop, law=dataclasses.replace(loop.law, gain=scaled))
            else:
                loop = dataclasses.replace(loop, **{field: scaled})
            spec = dataclasses.replace(spec, **{which: loop})
    return spec


def read_sweep(ctx: Ctx, value, spec: Spec) -> DesignSweep | None:
    """`sweep: {gains: {KEY: [low, high], ...}, map: [KEY, KEY], grid: N}` of `spec` (None: absent)."""
    if value is None:
        return None
    m = Map(ctx, value, "sweep", ("gains", "map", "grid"))
    known = gain_keys(spec)
    g = Map(ctx, m.required("gains"), "sweep.gains", tuple(known), null_ok=GAIN_KEYS)
    given = {k: v for k, v in g.value.items() if v is not None}      # a null range is an absent one
    if not given:
        raise ctx.error("sweep.gains", f"must name at least one gain; this spec has {', '.join(known)}")
    ranges = []
    for key, pair in given.items():
        path = f"sweep.gains.{key}"
        if not isinstance(pair, list) or len(pair) != 2:
            raise ctx.error(path, f"must be a range of factors [low, high], got {describe(pair)}")
        lo = number(ctx, pair[0], f"{path}[0]", gt=0, param=True)
        hi = number(ctx, pair[1], f"{path}[1]", gt=0, param=True)
        if hi < lo:
            raise ctx.error(path, f"must be [low, high] with low <= high, got [{lo:g}, {hi:g}]")
        for f, where in ((lo, 0), (hi, 1)):
            worst = max(abs(v) * f for v in nominal(spec, key))
            least = min(abs(v) * f for v in nominal(spec, key))
            if not (PARAM_RANGE[0] <= least and worst <= PARAM_RANGE[1]):
                raise ctx.error(f"{path}[{where}]", f"the factor {f:g} takes {key} outside {PARAM_RANGE[0]:g} "
                                f"to {PARAM_RANGE[1]:g}, the magnitudes a gain may have")
        ranges.append((key, lo, hi))
    chosen = _read_map(ctx, m, [k for k, _, _ in ranges])
    grid = m.get("grid", GRID_DEFAULT)
    if isinstance(grid, bool) or not isinstance(grid, int) or not 2 <= grid <= GRID_MAX:
        raise ctx.error("sweep.grid", f"must be a whole number from 2 to {GRID_MAX}, got {short(grid)}")
    if m.has("grid") and chosen is None:
        raise ctx.error("sweep.grid", "is the size of the map: it needs sweep.map")
    return DesignSweep(tuple(ranges), chosen, grid)


def _read_map(ctx: Ctx, m: Map, declared: list[str]) -> tuple[str, str] | None:
    if not m.has("map"):
        return None
    pair = m.get("map")
    if not isinstance(pair, list) or len(pair) != 2:
        raise ctx.error("sweep.map", f"must be two gains of sweep.gains [x, y], got {describe(pair)}")
    for i, key in enumerate(pair):
        if key not in declared:
            raise ctx.error(f"sweep.map[{i}]", f"{short(key)} is not among sweep.gains ({', '.join(declared)})")
    if pair[0] == pair[1]:
        raise ctx.error("sweep.map[1]", f"must differ from sweep.map[0] ({short(pair[0])})")
    return (pair[0], pair[1])
