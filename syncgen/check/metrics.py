"""Figures of merit of a simulated run (DESIGN.md, "Metrics"). Pure numpy, no other stage
(the band is a constant of the data model, which the spec's checks use too).

The errors `e` are per coordinate: the axes' `q - ref` in the configuration-space modes, the task
coordinates' `h(q) - h_ref` in the task modes, each in its own unit. The synchronization error is
what the mode synchronizes (`Sync`): `max_k e_k - min_k e_k` in the configuration-space modes; in
the task modes the sync components `(T e_h)_j`, the rows of T that are differences (entries of
both signs; T's common-mode rows, all of one sign, are not synchronization); plain `task` has none.

Peak error and recovery time are figures of one event, measured in its window: from the first event
(`simulation.events[0].at`, or the loss `verify`'s fault_tolerance simulates) up to the next cause,
the next event at a later time or the plant's step disturbance if that comes after the event,
whichever is first, else the end of the run (`recovery_window`). A disturbance that follows the
event is not the event's: the figures stop where it starts. The recovery time is the time after the
event from which |e_k| stays within the band up to the window's end; None: not back within the band
before the window ends (or already outside it at its last sample).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..spec.model import SETTLING_BAND, STEADY_WINDOW

SPREAD = "max_k e_k - min_k e_k"


@dataclass(frozen=True)
class AxisMetrics:
    name: str
    settling_time: float | None
    steady_state_error: float
    peak_error: float | None        # the largest |e_k| in the recovery window (None: no event)
    recovery_time: float | None     # s after the first event from which |e_k| stays within the band up to
    #                                 the window's end; None: no event, or not back within it before then
    unit: str = ""                  # of the error (the axis's position unit, or the task coordinate's)
    coordinate: str = ""            # what e_k is the error of: the axis, or task coordinate h_k
    recovery_band: float | None = None   # the band recovery_time is measured against (None: no event)

    def as_dict(self, name: str | None = None) -> dict:
        return {"name": self.name if name is None else name, "settling_time": self.settling_time,
                "steady_state_error": self.steady_state_error, "peak_error": self.peak_error,
                "recovery_time": self.recovery_time, "recovery_band": self.recovery_band, "unit": self.unit,
                "coordinate": self.coordinate or self.name}


NEXT_EVENT, STEP_DISTURBANCE, END_OF_RUN = "the next event", "the step disturbance", "the end of the run"


@dataclass(frozen=True)
class Window:
    """Where an event's peak error and recovery time are measured: start <= t <= end."""
    start: float          # s: the event
    end: float            # s: the next cause, or the end of the run
    until: str            # what ends it: NEXT_EVENT, STEP_DISTURBANCE or END_OF_RUN

    def as_dict(self) -> dict:
        return {"from": self.start, "to": self.end, "until": self.until}

    def text(self) -> str:
        return f"from the event at {self.start:g} s to {self.until} at {self.end:g} s"


def recovery_window(event: float | None, later_events=(), disturbance_at: float | None = None,
                    end_of_run: float = math.inf) -> Window | None:
    """The window of the event at `event` (None: no event, no window): it ends at the first of
    `later_events` after it, or at the step disturbance at `disturbance_at` if that comes after the
    event, whichever is first, else at `end_of_run`."""
    if event is None:
        return None
    causes = [(at, NEXT_EVENT) for at in later_events if at > event]
    if disturbance_at is not None and disturbance_at > event:
        causes.append((disturbance_at, STEP_DISTURBANCE))
    at, why = min(causes, default=(end_of_run, END_OF_RUN))
    return Window(event, at, why) if at < end_of_run else Window(event, end_of_run, END_OF_RUN)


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
    window: Window | None = None      # where peak_error and recovery_time are measured (None: no event)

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
        out["recovery_window"] = self.window.as_dict() if self.window is not None else None
        return out


def _last_exit(t: np.ndarray, outside: np.ndarray) -> float:
    """The time after which `outside` is never true again (t[0] if it never is)."""
    idx = np.flatnonzero(outside)
    if idx.size == 0:
        return float(t[0])
    if idx[-1] + 1 >= t.size:
        return float("inf")
    return float(t[idx[-1] + 1])


def event_figures(t: np.ndarray, ek: np.ndarray, window: Window, band: float) -> tuple:
    """(peak, recovery) of one |error| series `ek` in `window`: its largest value there, and the
    time after the event from which it stays within `band` up to the window's end (None: it is not
    back within the band by then; a NaN is outside). (None, None) if no sample lies in the window."""
    inside = (t >= window.start) & (t <= window.end)
    if not np.any(inside):
        return None, None
    with np.errstate(invalid="ignore"):
        peak = float(np.max(ek[inside]))
    if not band > 0:
        return peak, None
    outside = ~(ek[inside] <= band)
    if not np.any(outside):         # never left the band: back at once (not at the first sample after the event)
        return peak, 0.0
    value = _last_exit(t[inside], outside) - window.start
    return peak, (None if not np.isfinite(value) else max(0.0, value))


def _axis(t, ek, last, constant_reference, window, band) -> tuple:
    settling = None
    if constant_reference and 0 < ek[0] < np.inf:
        value = _last_exit(t, ~(ek <= SETTLING_BAND * ek[0]))   # a NaN error is outside the band
        settling = None if not np.isfinite(value) else value
    peak = recovery = limit = None
    if window is not None:
        limit = band if band is not None else SETTLING_BAND * ek[0]
        peak, recovery = event_figures(t, ek, window, limit)
    return settling, float(np.max(ek[last])), peak, recovery, limit


def compute(t: np.ndarray, e: np.ndarray, names: list[str], constant_reference: bool,
            first_event: float | None, max_abs_tau, band: float | None = None, units=None,
            sync: Sync | None = None, coordinates=None, effort_units=(), window_end: float | None = None,
            ended_by: str | None = None) -> Metrics:
    """t: (m,) times; e: (m, n) errors, of the axes `names` (or, given `coordinates`, of those task
    coordinates) in `units`. `first_event`: the time of the event whose peak error and recovery are
    measured (None: none), in the window from it to `window_end` (None: the end of the run), which
    `ended_by` names (NEXT_EVENT, STEP_DISTURBANCE; recovery_window() finds both). `band`: the band
    for recovery (None: 2% of e(0)). `sync`: what the sync error measures (None: the spread of the errors)."""
    last = t >= t[-1] - STEADY_WINDOW
    units = list(units) if units is not None else [""] * len(names)
    coords = list(coordinates) if coordinates is not None else list(names)
    window = None
    if first_event is not None:
        end = float(t[-1])
        window = (Window(first_event, window_end, ended_by or NEXT_EVENT)
                  if window_end is not None and window_end < end else Window(first_event, end, END_OF_RUN))
    axes = []
    for k, name in enumerate(names):
        settling, steady, peak, recovery, limit = _axis(t, np.abs(e[:, k]), last, constant_reference, window, band)
        axes.append(AxisMetrics(name, settling, steady, peak, recovery, unit=units[k], coordinate=coords[k],
                                recovery_band=limit))
    axes = tuple(axes)
    sync = sync or spread_sync(units)
    with np.errstate(invalid="ignore"):
        s = sync.signals(e)[last]
        figures = tuple(float(np.max(s[:, j])) for j in range(s.shape[1]))
    return Metrics(axes, float(np.max(figures)) if figures else None, tuple(float(v) for v in max_abs_tau), sync,
                   figures, coordinates is not None, tuple(effort_units), window)


def _number(v) -> float:
    """A figure the simulation printed: null is what numpy would have made NaN."""
    return math.nan if v is None else float(v)


def from_simulation(fig: dict, names: list[str], max_abs_tau, window: Window | None, units=None,
                    effort_units=()) -> Metrics:
    """The Metrics of a run from the figures the simulation computed itself (its summary's "metrics",
    templates/sim_metrics.c.j2): what `compute` gives from the trace of the same run (configuration-space
    modes; the sync error is the spread). `window`: the spec's first event's, as the simulation resolved it."""
    units = list(units) if units is not None else [""] * len(names)
    axes = []
    for k, name in enumerate(names):
        peak = recovery = limit = None
        if window is not None:
            limit = _number(fig["recovery_band"][k])
            if fig["window_samples"]:
                peak, recovery = _number(fig["peak_error"][k]), fig["recovery_time"][k]
        axes.append(AxisMetrics(name, fig["settling_time"][k], _number(fig["steady_state_error"][k]), peak,
                                recovery, unit=units[k], coordinate=name, recovery_band=limit))
    sync = _number(fig["sync_error"])
    return Metrics(tuple(axes), sync, tuple(float(v) for v in max_abs_tau), spread_sync(units), (sync,), False,
                   tuple(effort_units), window)
