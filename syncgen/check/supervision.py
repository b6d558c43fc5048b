"""What the supervisor did in the validation simulation (a spec with a `supervision` section): when it
tripped and on what, the errors before it did, whether the axes came to rest, and the checks verify
holds them to.

Figures (from <name>_sim.c's summary, computed at every sample): the first step that returned
<NAME>_FAULT, the flags then, max_k e_k - min_k e_k at that step, per axis the largest |q - ref| from the
first fault event to the trip, the largest speed before the trip, and the time from which every axis
stays below 1% of that speed (at rest), and the first time the sync-effort warning was up.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..spec.model import Spec
from ..synthesis.supervisor import BITS, FAULT_KINDS
from .result import Check

# the bits of <name>_fault_flags (supervisor.BITS) in words
KIND_NAMES = {bit: kind.replace("_", " ") + ("" if kind in FAULT_KINDS else " (warning)") for kind, bit in BITS.items()}


def flag_names(bits: int) -> str:
    """The names of the set bits of a <name>_fault_flags value, or 'none'."""
    names = [name for bit, name in KIND_NAMES.items() if bits & bit]
    return ", ".join(names) if names else "none"


@dataclass(frozen=True)
class Figures:
    first_fault: float | None          # s: the first fault event (simulation.events: fault)
    trip_time: float | None            # s: the first step that returned the fault status
    trip_flags: int
    sync_at_trip: float | None         # max_k e_k - min_k e_k at the trip
    peak_error: list                   # per axis, from the first fault event to the trip (None: no fault event)
    top_speed: float                   # the largest |dq| before the trip
    rest_time: float | None            # s: from then on every |dq| < 1% of top_speed (None: not at rest)
    effort_warning: float | None       # s: the sync-effort warning first up

    @property
    def delay(self) -> float | None:
        """s from the first fault event to the trip."""
        if self.trip_time is None or self.first_fault is None:
            return None
        return self.trip_time - self.first_fault

    @property
    def to_rest(self) -> float | None:
        """s from the trip until every axis is at rest."""
        if self.trip_time is None or self.rest_time is None:
            return None
        return self.rest_time - self.trip_time

    def as_dict(self) -> dict:
        return {"first_fault_event": self.first_fault, "trip_time": self.trip_time, "trip_delay": self.delay,
                "trip_flags": self.trip_flags, "trip_what": flag_names(self.trip_flags),
                "sync_error_at_trip": self.sync_at_trip, "peak_error_before_trip": self.peak_error,
                "top_speed": self.top_speed, "rest_time": self.rest_time, "time_to_rest": self.to_rest,
                "sync_effort_warning_time": self.effort_warning}


def figures(spec: Spec, summary: dict) -> Figures | None:
    """The supervisor's figures of one run; None without a supervision section."""
    if spec.supervision is None:
        return None
    faults = [ev.at for ev in spec.simulation.events if ev.fault is not None]
    return Figures(faults[0] if faults else None, summary["trip_time"], int(summary["trip_flags"]),
                   summary["trip_sync_error"], summary["peak_error_before_trip"], float(summary["top_speed"]),
                   summary["rest_time"], summary["effort_warning_time"])


def stopped(spec: Spec, summary: dict) -> float | None:
    """When the supervisor stopped the machine as a fault event asked it to (the trip time, at or after
    the first fault event); None otherwise. After it the tracking figures of the last second (settling,
    steady-state and sync error) describe a braked machine, not the design: verify and the sweep leave
    them to supervision.trip_time and rest_time."""
    f = figures(spec, summary)
    if f is None or f.trip_time is None or f.delay is None or f.delay < 0:
        return None
    return f.trip_time


def report_lines(spec: Spec, f: Figures) -> list[str]:
    """`syncgen simulate`'s lines on the supervisor."""
    if f.trip_time is None:
        line = "supervision: no trip"
    else:
        line = (f"supervision: tripped at {f.trip_time:.4f} s on {flag_names(f.trip_flags)}"
                + (f", {f.delay * 1e3:.2f} ms after the first fault event" if f.delay is not None else "")
                + (f"; sync error then {f.sync_at_trip:.3e}" if f.sync_at_trip is not None else "")
                + (f"; at rest {f.to_rest:.3f} s later (every |dq| below 1% of the top speed {f.top_speed:.3g})"
                   if f.to_rest is not None else "; not at rest by the end of the run"))
    lines = [line]
    if f.first_fault is not None and f.peak_error[0] is not None:
        lines.append("  peak |e| from the fault event to the trip: " + ", ".join(
            f"{ax.name} {v:.3e}" for ax, v in zip(spec.axes, f.peak_error)))
    if spec.supervision.sync_effort is not None:
        lines.append("  sync-effort warning: " + ("never up" if f.effort_warning is None
                                                  else f"up at {f.effort_warning:.4f} s"))
    return lines


def checks(spec: Spec, summary: dict) -> list[Check]:
    """verify's supervision checks on the nominal run."""
    f = figures(spec, summary)
    if f is None:
        return []
    sup, acc = spec.supervision, spec.acceptance
    out = []
    if f.first_fault is None:
        out.append(Check("supervision.no_false_trip", "tripped" if f.trip_time is not None else "no trip",
                         "no trip", f.trip_time is None, "supervision",
                         "the run has no fault event, so the supervisor must not trip"
                         + (f": it tripped at {f.trip_time:.4f} s on {flag_names(f.trip_flags)}; widen that limit"
                            if f.trip_time is not None else "")))
        if sup.sync_effort is not None:
            out.append(Check("supervision.no_false_warning", "raised" if f.effort_warning is not None else "not raised",
                             "not raised", f.effort_warning is None, "supervision.sync_effort",
                             "the run has no fault event, so the sync-effort warning must stay down"
                             + (f": it rose at {f.effort_warning:.4f} s" if f.effort_warning is not None else "")))
        return out
    early = f.trip_time is not None and f.trip_time < f.first_fault
    delay = f.delay
    out.append(Check("supervision.trip_time", "no trip" if f.trip_time is None else
                     ("before the fault" if early else delay), f"<= {acc.trip_time_max:g}",
                     f.trip_time is not None and not early and delay <= acc.trip_time_max + 1e-12,
                     "acceptance.trip_time_max",
                     f"s from the first fault event at {f.first_fault:g} s to the supervisor's trip"
                     + (f" on {flag_names(f.trip_flags)}" if f.trip_time is not None else "")
                     + (f"; sync error at the trip {f.sync_at_trip:.3e}" if f.sync_at_trip is not None else "")
                     + ("; peak |e| before it: " + ", ".join(f"{ax.name} {v:.3e}" for ax, v in zip(spec.axes, f.peak_error))
                        if f.peak_error and f.peak_error[0] is not None else "")))
    if f.trip_time is not None and sup.action == "brake":
        out.append(Check("supervision.rest_time", "not at rest" if f.to_rest is None else f.to_rest,
                         f"<= {acc.rest_time_max:g}", f.to_rest is not None and f.to_rest <= acc.rest_time_max,
                         "acceptance.rest_time_max",
                         f"s from the trip until every axis stays below 1% of the top speed before it "
                         f"({f.top_speed:.3g}), braked"))
    if sup.sync_effort is not None:
        binding = [ev.at for ev in spec.simulation.events if ev.fault == "binding"]
        if binding:
            before = f.effort_warning is not None and (f.trip_time is None or f.effort_warning <= f.trip_time)
            out.append(Check("supervision.sync_effort", "not raised" if f.effort_warning is None
                             else f.effort_warning - binding[0], "before the trip", before, "supervision.sync_effort",
                             "s from the binding's start to the sync-effort warning, which must come before any "
                             "trip: synchronization would otherwise hide the binding axis"))
    return out
