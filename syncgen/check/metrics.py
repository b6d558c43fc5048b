"""Figures of merit of a simulated run (DESIGN.md, "Metrics"). Pure numpy, no other stage
(the band is a constant of the data model, which the spec's checks use too).

The errors `e` are per coordinate: the axes' `q - ref` in the configuration-space modes, the task
coordinates' `h(q) - h_ref` in the task modes, each in its own unit. The synchronization error is
what the mode synchronizes (`Sync`): `max_k e_k - min_k e_k` in the configuration-space modes; in
the task modes the sync components `(T e_h)_j`, the rows of T that are differences (entries of
both signs; T's common-mode rows, all of one sign, are not synchronization); plain `task` has none.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..spec.model import SETTLING_BAND, STEADY_WINDOW

SPREAD = "max_k e_k - min_k e_k"


@dataclass(frozen=True)
class AxisMetrics:
    name: str
    settling_time: float | None
    steady_state_error: float
    peak_error: float | None
    recovery_time: float | None     # s after the first event until |e_k| stays within the band
    unit: str = ""                  # of the error (the axis's position unit, or the task coordinate's)
    coordinate: str = ""            # what e_k is the error of: the axis, or task coordinate h_k

    def as_dict(self, name: str | None = None) -> dict:
        return {"name": self.name if name is None else name, "settling_time": self.settling_time,
                "steady_state_error": self.steady_state_error, "peak_error": self.peak_error,
                "recovery_time": self.recovery_time, "unit": self.unit, "coordinate": self.coordinate or self.name}


@dataclass(frozen=True)
class Sync:
    """What a run's synchronization error measures. `rows` None: the spread max_k e_k - min_k e_k
    (configuration-space modes); else the components rows @ e, named `names`, in `units` (task modes;
    no rows: the mode synchronizes nothing)."""
    rows: np.ndarray | None
    names: tuple[str, ...]
    units: tuple[str, ...]
    definition: str
    indices: tuple[int, ...] = ()     # the row of T each component is (task modes)

    def signals(self, e: np.ndarray) -> np.ndarray:
        """(m, p) time series of the sync components of the errors e (m, n)."""
        if self.rows is None:
            with np.errstate(invalid="ignore"):    # a diverged run's inf - inf is NaN, which fails every limit
                return (np.max(e, axis=1) - np.min(e, axis=1))[:, None]
        return np.abs(e @ self.rows.T) if self.rows.size else np.zeros((e.shape[0], 0))


def _common(units) -> str:
    units = set(units)
    return units.pop() if len(units) == 1 else ("mixed: " + ", ".join(sorted(u or "?" for u in units)))


def spread_sync(units) -> Sync:
    """The configuration-space modes' sync error: the spread of the axes' errors."""
    return Sync(None, (SPREAD,), (_common(units),), SPREAD)


def _term(c: float, name: str, first: bool) -> str:
    sign = "-" if c < 0 else ("" if first else "+")
    mag = abs(c)
    return f"{sign}{'' if mag == 1 else format(mag, '.4g') + '*'}{name}"


def task_sync(T: np.ndarray | None, names, units) -> Sync:
    """The task modes' sync components: the rows of T with entries of both signs, applied to e_h."""
    if T is None:
        return Sync(np.zeros((0, len(names))), (), (), "none: mode task synchronizes no coordinates")
    T = np.asarray(T, dtype=float)
    tol = 1e-12 * np.max(np.abs(T))
    indices = tuple(j for j, r in enumerate(T) if np.any(r > tol) and np.any(r < -tol))
    picked = [T[j] for j in indices]
    labels, row_units = [], []
    for r in picked:
        used = [k for k in range(len(r)) if abs(r[k]) > tol]
        labels.append(" ".join(_term(r[k], names[k], i == 0) for i, k in enumerate(used)).replace(" -", " - ")
                      .replace(" +", " + "))
        row_units.append(_common(units[k] for k in used))
    rows = np.array(picked).reshape(len(picked), T.shape[1])
    return Sync(rows, tuple(labels), tuple(row_units), "|(T e_h)_j| over T's difference rows", indices)


@dataclass(frozen=True)
class Metrics:
    axes: tuple[AxisMetrics, ...]
    sync_error: float | None          # None: the mode synchronizes nothing (plain task mode)
    max_abs_tau: tuple[float, ...]
    sync: Sync | None = None          # None: the spread of unnamed errors
    sync_components: tuple[float, ...] = ()   # the figure of each of sync.names
    task: bool = False                # the errors are the task coordinates' (not the axes')
    effort_units: tuple[str, ...] = ()

    def as_dict(self) -> dict:
        sync = self.sync or spread_sync(a.unit for a in self.axes)
        out = {"axes": [a.as_dict() for a in self.axes],
               "sync_error": self.sync_error, "max_abs_tau": list(self.max_abs_tau),
               "effort_units": list(self.effort_units),
               "sync_error_definition": sync.definition,
               "sync_error_unit": _common(sync.units) if sync.units else None,
               "sync_components": [{"name": n, "unit": u, "sync_error": v}
                                   for n, u, v in zip(sync.names, sync.units, self.sync_components)]}
        out["task_coordinates"] = [a.as_dict(name=a.coordinate) for a in self.axes] if self.task else None
        return out


def _last_exit(t: np.ndarray, outside: np.ndarray) -> float:
    """The time after which `outside` is never true again (t[0] if it never is)."""
    idx = np.flatnonzero(outside)
    if idx.size == 0:
        return float(t[0])
    if idx[-1] + 1 >= t.size:
        return float("inf")
    return float(t[idx[-1] + 1])


def _axis(t, ek, last, constant_reference, first_event, band) -> tuple:
    settling = None
    if constant_reference and 0 < ek[0] < np.inf:
        value = _last_exit(t, ~(ek <= SETTLING_BAND * ek[0]))   # a NaN error is outside the band
        settling = None if not np.isfinite(value) else value
    peak = recovery = None
    if first_event is not None:
        after = t >= first_event
        peak = float(np.max(ek[after])) if np.any(after) else None
        limit = band if band is not None else SETTLING_BAND * ek[0]
        if np.any(after) and limit > 0:
            value = _last_exit(t[after], ~(ek[after] <= limit)) - first_event
            recovery = None if not np.isfinite(value) else max(0.0, value)
    return settling, float(np.max(ek[last])), peak, recovery


def compute(t: np.ndarray, e: np.ndarray, names: list[str], constant_reference: bool,
            first_event: float | None, max_abs_tau, band: float | None = None, units=None,
            sync: Sync | None = None, coordinates=None, effort_units=()) -> Metrics:
    """t: (m,) times; e: (m, n) errors, of the axes `names` (or, given `coordinates`, of those task
    coordinates) in `units`. `band`: the acceptance band for recovery (None: 2% of e(0)).
    `sync`: what the sync error measures (None: the spread of the errors)."""
    last = t >= t[-1] - STEADY_WINDOW
    units = list(units) if units is not None else [""] * len(names)
    coords = list(coordinates) if coordinates is not None else list(names)
    axes = tuple(AxisMetrics(name, *_axis(t, np.abs(e[:, k]), last, constant_reference, first_event, band),
                             unit=units[k], coordinate=coords[k]) for k, name in enumerate(names))
    sync = sync or spread_sync(units)
    with np.errstate(invalid="ignore"):
        s = sync.signals(e)[last]
        figures = tuple(float(np.max(s[:, j])) for j in range(s.shape[1]))
    return Metrics(axes, float(np.max(figures)) if figures else None, tuple(float(v) for v in max_abs_tau), sync,
                   figures, coordinates is not None, tuple(effort_units))
