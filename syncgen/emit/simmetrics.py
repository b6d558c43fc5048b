"""The constants of the simulation's own figures of merit (templates/sim_metrics.c.j2), which a sweep reads
instead of a trace: the settling band, the steady-state window, and the first event's recovery window and
band resolved here as syncgen/check/metrics.py resolves them for the trace of the run.

The configuration-space modes only: in the task modes the errors are h(q) - h_ref, and the trace is read."""

from __future__ import annotations

import math

from ..spec.model import SETTLING_BAND, STEADY_WINDOW, TASK_MODES, Spec


def last_time(spec: Spec) -> float:
    """The last recorded time as the trace writes it ("%.9g" of STEPS Ts, read back)."""
    steps = int(round(spec.simulation.duration / spec.sample_time))
    return float(format(steps * spec.sample_time, ".9g"))


def window(spec: Spec) -> tuple[float, float] | None:
    """(start, end) of the recovery window of the spec's first tracking event, as simulate.event_window and
    metrics.compute resolve it for the run's trace: to the next event or the step disturbance after it,
    else the last recorded time (None: no tracking event)."""
    sim = spec.simulation
    events = [ev.at for ev in sim.events if ev.tracking is not None]
    if not events:
        return None
    start, end = events[0], last_time(spec)
    step = sim.plant.step_disturbance
    causes = [at for at in events[1:] if at > start] + ([step.at] if step and step.at > start else [])
    at = min(causes, default=end)
    return start, (at if at < end else end)


def context(spec: Spec) -> dict:
    """The template's `metrics` (False in the task modes)."""
    if spec.coupling.mode in TASK_MODES:
        return {"metrics": False}
    w = window(spec)
    band = spec.acceptance.steady_state_error_max
    return {"metrics": {
        "settling_band": repr(SETTLING_BAND), "steady_window": repr(STEADY_WINDOW),
        "window_start": repr(w[0]) if w else "-1.0", "window_end": repr(w[1]) if w else "-1.0",
        "recovery_band": repr(float(band)) if band is not None and math.isfinite(band) else "-1.0",
        "constant_reference": int(spec.simulation.reference.type == "constant")}}
