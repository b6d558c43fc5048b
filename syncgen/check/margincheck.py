"""verify's margin checks: every loop broken at the plant input (margins.py) against the acceptance section's
thresholds (Ms, phase, gain and delay margins), and the consistency of that analysis with the certificate."""

from __future__ import annotations

import math

from ..synthesis.law import Design
from . import margins as _margins
from .margins import LoopMargins
from .result import Check


def _hz(w: float | None) -> str:
    return "-" if w is None else f"{w / (2 * math.pi):.4g} Hz"


def _db(v: float) -> str:
    return "none" if math.isinf(v) else f"{v:.3g} dB"


def figures_text(m: LoopMargins) -> str:
    """Every figure of one loop, in words."""
    pm = "no gain crossover" if math.isinf(m.phase_margin) else f"{m.phase_margin:.3g} deg at {_hz(m.gain_crossover)}"
    delay = ("none" if math.isinf(m.delay_margin) else
             f"{m.delay_margin * 1e3:.4g} ms ({m.delay_margin_samples:.3g} samples)")
    return (f"gain margin +{_db(m.gain_margin)} / -{_db(m.lower_gain_margin)} (nearest at {_hz(m.phase_crossover)}), "
            f"phase margin {pm}, delay margin {delay}, Ms {m.sensitivity_peak:.3g} at {_hz(m.sensitivity_peak_at)}, "
            f"disk margins {m.disk_gain_margin:.3g} dB / {m.disk_phase_margin:.3g} deg")


def headroom(m: LoopMargins, acc) -> list[tuple[str, str, float, str]]:
    """(acceptance key, figure, figure / threshold (>= 1: met), the shortfall in words) of the four thresholds."""
    gm = min(m.gain_margin, m.lower_gain_margin)
    return [("sensitivity_peak_max", "Ms", acc.sensitivity_peak_max / m.sensitivity_peak,
             f"Ms {m.sensitivity_peak:.3g} > {acc.sensitivity_peak_max:g}"),
            ("phase_margin_min", "phase margin", m.phase_margin / acc.phase_margin_min,
             f"phase margin {m.phase_margin:.3g} deg < {acc.phase_margin_min:g}"),
            ("gain_margin_min", "gain margin", gm / acc.gain_margin_min,
             f"gain margin {gm:.3g} dB < {acc.gain_margin_min:g}"),
            ("delay_margin_min", "delay margin", m.delay_margin_samples / acc.delay_margin_min,
             f"delay margin {m.delay_margin_samples:.3g} samples < {acc.delay_margin_min:g}")]


def shortfalls(m: LoopMargins, acc) -> list[tuple[str, str]]:
    """(acceptance key, what falls short) for each threshold the loop misses (a NaN figure misses)."""
    return [(key, text) for key, _, ratio, text in headroom(m, acc) if not ratio >= 1.0]


def margin_checks(d: Design, loops: list[LoopMargins] | None = None) -> list[Check]:
    """One check per loop and plant (every threshold; info only for a nonlinear law, whose margins are its
    linear part's), and one that the loops closed again have the certificate's poles."""
    loops = _margins.margins(d) if loops is None else loops
    acc, linear = d.spec.acceptance, _margins.judged(d.spec)
    threshold = (f"Ms<={acc.sensitivity_peak_max:g} PM>={acc.phase_margin_min:g} GM>={acc.gain_margin_min:g} "
                 f"DM>={acc.delay_margin_min:g}")
    out = []
    for m in loops:
        short = shortfalls(m, acc)
        where = f"loop broken at {m.where}, the others closed, {m.plant.replace('_', ' ')} plant: "
        value = f"PM {m.phase_margin:.3g}" if not math.isinf(m.phase_margin) else "no crossover"
        if not linear:
            out.append(Check(f"margins.{m.name}.{m.plant}", value, "info", True, "control.law",
                             where + figures_text(m) + "; the law's linear part only (Psi inside its boundary "
                             "layer, or its discontinuous part removed), not judged"))
            continue
        out.append(Check(f"margins.{m.name}.{m.plant}", value, threshold, not short,
                         "acceptance." + short[0][0] if short else "acceptance",
                         where + figures_text(m) + ("; short: " + "; ".join(s for _, s in short) if short else "")))
    worst = float(max((m.closure_error for m in loops), default=0.0))
    out.append(Check("margins.closure", worst, f"<= {_margins.CLOSURE_TOL:g}", worst <= _margins.CLOSURE_TOL, "",
                     f"the {len(loops)} loop transfers closed again have the certificate's poles (the backward error "
                     "of each pole in the other matrix, balanced): the margins and the certificate are one loop"))
    return out
