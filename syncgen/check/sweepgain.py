"""Design points: the sweep over the spec's gains (`sweep` section) and its pass/fail map.

Gains are compiled constants of the generated C, so every design point is designed and compiled
where it runs: in this process's thread pool (locally; the compiler runs as a subprocess, so
points overlap over the cores) or on a Dask worker (sweepdask.py), which then needs a C compiler.
A point that the design refuses (a singular Omega, say) or that does not compile counts as failed
with the reason in its figures.

The map (`verify --plot DIR`): the two gains of `sweep.map` on a grid x grid lattice of factors,
geometric from low to high, the other gains at the spec's values, the plant the spec's
`simulation.plant`; each cell is judged as a sweep run (score <= 1 passes), which is the verdict of
the `simulation.*` and `acceptance.*` checks of a `verify` of that design point.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import SyncgenError
from ..spec.gains import gain_keys, nominal, with_gains
from ..spec.model import Spec
from ..synthesis.law import Design
from ..toolchain.cc import CompileError
from . import sweep as _sweep
from .simulate import compile_sim, run_sim, traceless


def run_point(spec: Spec, plant: dict, gains: dict, cc: str | None = None, tag: str = "") -> tuple[float, dict]:
    """Design, compile and simulate `spec` with gain factors `gains` on `plant`: (score, figures)."""
    point = with_gains(spec, gains)
    try:
        d = _sweep.design_of(point)
        with tempfile.TemporaryDirectory(prefix="syncgen-point-") as tmp:
            exe = compile_sim(d, Path(tmp), cc=cc)
            return _sweep.score(d, run_sim(d, exe, plant=_sweep._to_sim(d, plant), tag=tag, trace=not traceless(d)))
    except CompileError as exc:
        return float("inf"), {"error": f"does not compile: {exc.output[:300]}"}
    except SyncgenError as exc:          # the design refuses the point (a singular Omega, ...)
        return float("inf"), {"error": str(exc)[:300]}


@dataclass(frozen=True)
class GainMap:
    """Pass and fail over two gains. `scores[j][i]` is the cell at factors (xs[i], ys[j])."""
    x: str                        # gain key on the horizontal axis (sweep.map[0])
    y: str                        # on the vertical axis (sweep.map[1])
    xs: tuple[float, ...]         # factors on the spec's value of x, geometric from low to high
    ys: tuple[float, ...]
    scores: tuple[tuple[float, ...], ...]   # figure / limit of each cell (<= 1 passes; inf: unstable or refused)
    errors: tuple[tuple[str, ...], ...]     # why a cell has no simulation ('' where it has one)
    units: tuple[str, str]        # of the gains x and y ('' dimensionless)
    nominal: tuple[tuple[float, ...], tuple[float, ...]]   # the spec's values of x and y (per axis)
    elapsed: float = 0.0
    backend: str = "local"

    @property
    def passed(self) -> np.ndarray:
        return np.asarray(self.scores) <= 1.0

    def pass_range(self, along: str) -> tuple[float, float | None, float | None]:
        """On the row (along='x') or column (along='y') of cells nearest the nominal design (factor 1 of
        the other gain): (that other factor, the smallest and largest passing factor; None: none passes)."""
        ok = self.passed
        if along == "x":
            k = int(np.argmin(np.abs(np.log(self.ys))))
            line, values, at = ok[k], self.xs, self.ys[k]
        else:
            k = int(np.argmin(np.abs(np.log(self.xs))))
            line, values, at = ok[:, k], self.ys, self.xs[k]
        passing = [v for v, p in zip(values, line) if p]
        return (at, min(passing), max(passing)) if passing else (at, None, None)


def points(spec: Spec) -> list[tuple[float, float]]:
    """The map's (x factor, y factor) cells, row by row (y outer)."""
    xs, ys = axes_of(spec)
    return [(fx, fy) for fy in ys for fx in xs]


def axes_of(spec: Spec) -> tuple[tuple[float, ...], tuple[float, ...]]:
    ranges = {k: (lo, hi) for k, lo, hi in spec.sweep.gains}
    x, y = spec.sweep.map
    return tuple(tuple(float(v) for v in np.geomspace(*ranges[k], spec.sweep.grid)) for k in (x, y))


def gain_map(d: Design, scheduler: str | None = None, cc: str | None = None, progress=None) -> GainMap:
    """The pass/fail map of `d.spec`'s `sweep.map` (locally, or on the Dask scheduler `scheduler`)."""
    import time
    spec = d.spec
    x, y = spec.sweep.map
    plant = _sweep.nominal_plant(spec)
    items = [(i, plant, {x: fx, y: fy}) for i, (fx, fy) in enumerate(points(spec))]
    t0 = time.perf_counter()
    if scheduler:
        from . import sweepdask
        results, _, _, backend = sweepdask.run(spec, items, None, scheduler, progress=progress)
    else:
        results, threads = _sweep.run_local(spec, items, None, progress=progress, cc=cc)
        backend = f"local (threads: {threads})"
    results = sorted(results, key=lambda r: r[0])
    xs, ys = axes_of(spec)
    g = len(xs)
    rows = [results[j * g:(j + 1) * g] for j in range(g)]
    keys = gain_keys(spec)
    return GainMap(x, y, xs, ys, tuple(tuple(r[1] for r in row) for row in rows),
                   tuple(tuple(r[2].get("error", "") for r in row) for row in rows), (keys[x], keys[y]),
                   (nominal(spec, x), nominal(spec, y)), time.perf_counter() - t0, backend)
