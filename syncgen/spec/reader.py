"""Checked reading of a loaded YAML tree: every value is taken at its YAML path, and every
rejection is a SpecError that names that path and its line (loader.py and scenario.py read format v1
with these). A null value is an absent key throughout (`Map.get`, `Map.has`, `Map.optional`).
Messages quote spec values only through `short` (an excerpt); SpecError escapes and cuts the rest."""

from __future__ import annotations

import difflib
import math
import re
import sys
from typing import Callable

from ..errors import SpecError
from .model import nearest_line

# Magnitude of a controller parameter (the numbers that become constants of the generated C), unless 0:
# beyond it a value is a unit mistake, and its reciprocal or powers overflow (float's range is 1e-38..3e38).
PARAM_RANGE = (1e-12, 1e12)

IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*")     # used with fullmatch: `$` would let "q1\n" through
C_KEYWORDS = frozenset("""auto break case char const continue default do double else enum extern float for goto
if inline int long register restrict return short signed sizeof static struct switch typedef union unsigned
void volatile while _Bool _Complex _Imaginary bool true false NULL main errno assert math""".split())
MAXIDENT = 31
DBL_MIN = sys.float_info.min        # the smallest normal double: below it (but not 0), a value is subnormal


class Ctx:
    def __init__(self, lines: dict[str, int], source: str):
        self.lines = lines
        self.source = source

    def error(self, path: str, message: str) -> SpecError:
        return SpecError(message, path=path, line=nearest_line(self.lines, path), source=self.source)


def short(value) -> str:
    if isinstance(value, str):
        return repr(value) if len(value) < 60 else repr(value[:57] + "...")
    text = repr(value)
    return text if len(text) < 60 else text[:57] + "..."


class Map:
    """A YAML mapping being read: take keys one by one, then `done()` rejects the rest."""

    def __init__(self, ctx: Ctx, value, path: str, allowed: tuple[str, ...], null_ok: tuple[str, ...] = ()):
        """`null_ok`: keys of the format that do not apply here (another law's keys, say) but are
        accepted with a null value, which means absent; any other key not in `allowed` is an error."""
        if not isinstance(value, dict):
            raise ctx.error(path or "(document)", f"must be a mapping of keys, got {describe(value)}")
        self.ctx, self.value, self.path, self.allowed = ctx, value, path, allowed
        for key in value:
            if key not in allowed and not (key in null_ok and value[key] is None):
                near = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
                hint = f"; did you mean {near[0]!r}?" if near else f"; allowed keys: {', '.join(allowed)}"
                raise ctx.error(self.sub(key), f"unknown key {short(str(key))}{hint}")

    def sub(self, key) -> str:
        return f"{self.path}.{key}" if self.path else str(key)

    def has(self, key: str) -> bool:
        """The key is given with a value (null counts as absent)."""
        return self.value.get(key) is not None

    def get(self, key: str, default=None):
        """The value, or `default` when the key is absent or null (but not when it is 0, [] or '')."""
        value = self.value.get(key)
        return default if value is None else value

    def required(self, key: str):
        if key not in self.value or self.value[key] is None:
            raise self.ctx.error(self.sub(key), "is required")
        return self.value[key]


def describe(value) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"a boolean ({value})"
    if isinstance(value, (int, float)):
        return f"a number ({value})"
    if isinstance(value, str):
        return f"a string ({short(value)})"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    return type(value).__name__


Hint = Callable[[float], "str | None"]


def number(ctx: Ctx, value, path: str, *, gt: float | None = None, ge: float | None = None,
            lt: float | None = None, le: float | None = None, param: bool = False,
            hint: Hint | None = None) -> float:
    """A finite, normal number (0 or at least DBL_MIN in magnitude: it may reach a generated file)
    within the bounds. `param`: a controller parameter, which becomes a constant of the generated C:
    unless 0, its magnitude must lie within PARAM_RANGE. `hint(value)`: the likely intent (a unit
    prefix off), added to a bound's message."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.error(path, f"must be a number, got {describe(value)}")
    try:
        value = float(value)
    except OverflowError:               # an integer beyond the range of a double
        value = math.copysign(math.inf, value)
    if not math.isfinite(value):
        raise ctx.error(path, f"must be a finite number, got {value}")
    if param and value != 0 and not PARAM_RANGE[0] <= abs(value) <= PARAM_RANGE[1]:
        raise ctx.error(path, f"magnitude must lie within {PARAM_RANGE[0]:g} to {PARAM_RANGE[1]:g} (SI units), "
                              f"got {value:g}")
    if value != 0 and abs(value) < DBL_MIN:
        raise ctx.error(path, f"{value:g} is subnormal (closer to 0 than the smallest normal double, "
                              f"{DBL_MIN:.4g}); write 0 or a value of a sensible magnitude")
    for bound, ok, op in ((gt, lambda b: value > b, ">"), (ge, lambda b: value >= b, ">="),
                          (lt, lambda b: value < b, "<"), (le, lambda b: value <= b, "<=")):
        if bound is not None and not ok(bound):
            extra = hint(value) if hint is not None else None
            raise ctx.error(path, f"must be {op} {bound:g}, got {value:g}" + (f"; {extra}" if extra else ""))
    return value


def prefix_hint(unit: str, low: float, high: float, prefixes=((1e-3, "m"),), ratio: float = 10.0) -> Hint:
    """A hint for a value given in a prefixed unit (ms, us, ...) where `unit` is meant: the readings
    of the value that fall within [low, high], such as `seconds; did you mean 125e-6 (125 us)?`.
    Only for an obvious slip: a value at least `ratio` times the bound `high` it exceeds."""
    def hint(value: float) -> str | None:
        fits = [(f, p) for f, p in prefixes if low <= value * f <= high]
        if not fits or value < ratio * high:
            return None
        text = f"{value:g}"
        exp = {1e-3: "e-3", 1e-6: "e-6", 1e-9: "e-9"}

        def reading(f: float) -> str:
            return f"{text}{exp[f]}" if "e" not in text and f in exp else f"{value * f:g}"
        options = " or ".join(f"{reading(f)} ({text} {p}{unit_symbol(unit)})" for f, p in fits[:2])
        return f"the unit is {unit}: did you mean {options}?"
    return hint


def unit_symbol(unit: str) -> str:
    return {"seconds": "s", "hertz": "Hz"}.get(unit, unit)


def vector(ctx: Ctx, value, path: str, n: int, **bounds) -> tuple[float, ...]:
    """A scalar (broadcast to n) or a list of exactly n numbers."""
    if isinstance(value, list):
        if len(value) != n:
            raise ctx.error(path, f"must be a scalar or a list of {n} numbers (one per axis), got {len(value)}")
        return tuple(number(ctx, v, f"{path}[{i}]", **bounds) for i, v in enumerate(value))
    return (number(ctx, value, path, **bounds),) * n


def identifier(ctx: Ctx, value, path: str) -> str:
    if not isinstance(value, str):
        raise ctx.error(path, f"must be a name (a C identifier), got {describe(value)}")
    if not IDENT.fullmatch(value):
        raise ctx.error(path, f"must be a C identifier (a letter, then letters, digits or _), got {short(value)}")
    if len(value) > MAXIDENT:
        raise ctx.error(path, f"must be at most {MAXIDENT} characters, got {len(value)}")
    if value in C_KEYWORDS:
        raise ctx.error(path, f"{value!r} is a C keyword or reserved name")
    return value


def choice(ctx: Ctx, value, path: str, choices) -> str:
    if not isinstance(value, str) or value not in choices:
        got = short(value) if isinstance(value, str) else describe(value)
        raise ctx.error(path, f"must be one of {', '.join(choices)}; got {got}")
    return value
