"""Figures of merit of a simulated run (DESIGN.md, "Metrics"). Pure numpy, no other stage
(the band is a constant of the data model, which the spec's checks use too)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..spec.model import SETTLING_BAND

STEADY_WINDOW = 1.0        # s: steady-state and sync figures are taken over the last second


@dataclass(frozen=True)
class AxisMetrics:
    name: str
    settling_time: float | None
    steady_state_error: float
    peak_error: float | None
    recovery_time: float | None     # s after the first event until |e_k| stays within the band


@dataclass(frozen=True)
class Metrics:
    axes: tuple[AxisMetrics, ...]
    sync_error: float
    max_abs_tau: tuple[float, ...]

    def as_dict(self) -> dict:
        return {"axes": [{"name": a.name, "settling_time": a.settling_time,
                          "steady_state_error": a.steady_state_error, "peak_error": a.peak_error,
                          "recovery_time": a.recovery_time} for a in self.axes],
                "sync_error": self.sync_error, "max_abs_tau": list(self.max_abs_tau)}


def _last_exit(t: np.ndarray, outside: np.ndarray) -> float:
    """The time after which `outside` is never true again (t[0] if it never is)."""
    idx = np.flatnonzero(outside)
    if idx.size == 0:
        return float(t[0])
    if idx[-1] + 1 >= t.size:
        return float("inf")
    return float(t[idx[-1] + 1])


def compute(t: np.ndarray, e: np.ndarray, names: list[str], constant_reference: bool,
            first_event: float | None, max_abs_tau, band: float | None = None) -> Metrics:
    """t: (m,) times; e: (m, n) errors. `band`: the acceptance band for recovery (None: 2% of e(0))."""
    last = t >= t[-1] - STEADY_WINDOW
    axes = []
    for k, name in enumerate(names):
        ek = np.abs(e[:, k])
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
        axes.append(AxisMetrics(name, settling, float(np.max(ek[last])), peak, recovery))
    with np.errstate(invalid="ignore"):        # a diverged run's inf - inf is NaN, which fails every limit
        spread = np.max(e[last], axis=1) - np.min(e[last], axis=1)
    return Metrics(tuple(axes), float(np.max(spread)), tuple(float(v) for v in max_abs_tau))
