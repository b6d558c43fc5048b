"""verify's margin checks: every loop broken at the plant input (margins.py) against the acceptance section's
thresholds (Ms, phase, gain and delay margins), and the consistency of that analysis with the certificate."""

from __future__ import annotations

import math

import numpy as np

from ..synthesis.law import Design
from . import certify as _certify, margins as _margins, twomass as _twomass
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
    """(acceptance key, what falls short) for each threshold the loop misses (a NaN figure misses); a loop that
    is unstable closed misses every one (its margins describe no stable loop)."""
    if not m.closed_radius < 1.0 - _certify.NEUTRAL_TOL:
        return [("sensitivity_peak_max", f"the loop closed is not stable (spectral radius {m.closed_radius:.9g}): "
                 "its margins describe no stable loop")]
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
                     "of each pole in the other matrix, balanced, or the matrices' relative difference, which bounds "
                     "it, when that is below 1e-12): the margins and the certificate are one loop"))
    return out


def resonance_checks(d: Design, loops: list[LoopMargins]) -> list[Check]:
    """One check per compliant axis (simulation.plant.load_inertia > 0): its first resonance and anti-resonance
    (twomass.py), where they lie against the loop's crossover at the rigid plant, and whether the loop against
    the compliant plant is stable (the certificate there) with the axis's loop meeting the margin thresholds."""
    spec = d.spec
    res = _twomass.resonances(spec)
    if not res:
        return []
    cert = _certify.certify(d, dict(_margins.plants(spec))["compliant"])
    rigid = "simulated_inertia" if any(v != 1.0 for v in spec.simulation.plant.inertia_scale) else "nominal"
    acc, linear = spec.acceptance, _margins.judged(spec)
    out = []
    for r in res:
        own = {m.plant: m for m in loops if m.name == r.name}
        fc, flex = own[rigid].gain_crossover, own["compliant"]
        f_r, f_a = r.omega_r / (2 * math.pi), r.omega_a / (2 * math.pi)
        text = f"first resonance {f_r:.4g} Hz (anti-resonance {f_a:.4g} Hz, damping ratio {r.damping_ratio:.2g}) "
        if fc is None:
            text += "(the loop at the rigid plant has no gain crossover)"
        else:
            text += (f"lies {'below' if r.omega_r < fc else 'above'} the loop's crossover {_hz(fc)} "
                     f"({r.omega_r / fc:.3g} x, the loop broken at the torque of {r.name} at the rigid plant)")
        text += f"; encoder on the {r.encoder} side: "
        short = shortfalls(flex, acc) if linear else []
        if not cert.stable:
            worst = cert.modes[0]
            rate = abs(np.log(complex(worst.z))) / spec.sample_time
            text += (f"the loop against the compliant plant is unstable (spectral radius {cert.spectral_radius:.6g}, "
                     f"its mode at {_hz(rate)} in {'+'.join(worst.states)})")
        elif short:
            text += ("the loop against the compliant plant is stable, but its margins fall short: "
                     + "; ".join(s for _, s in short) + f" ({figures_text(flex)})")
        else:
            text += ("the loop against the compliant plant is stable" +
                     (f" and meets the margin thresholds: {figures_text(flex)}" if linear else
                      " (the law's linear part; its margins are not judged)"))
        ok = cert.stable and not short
        out.append(Check(f"resonance.{r.name}", f"{f_r:.4g} Hz", "stable" + (", margins met" if linear else ""),
                         ok, "acceptance." + short[0][0] if short and cert.stable else "simulation.plant.stiffness",
                         text))
    return out
