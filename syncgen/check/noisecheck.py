"""verify's noise checks (a spec with a `sensors` section): the torque ripple that encoder quantization
leaves at steady state, with its linear prediction and the gains that drive it (noise.py), and the
velocity estimate's error, all from the validation simulation's summary."""

from __future__ import annotations

import math

from ..spec.sensors import default_velocity_error
from ..synthesis.law import Design
from . import noise
from .result import Check


def _regime(rms: float, white: float | None, hunting: float | None) -> str:
    """The simulated RMS as a multiple of the nearer analytic figure (on a log scale), e.g. '0.91 x hunting'."""
    figures = [(name, v) for name, v in (("white", white), ("hunting", hunting)) if v]
    if not figures or rms <= 0:
        return "none"
    name, v = min(figures, key=lambda nv: abs(math.log(rms / nv[1])))
    return f"{rms / v:.2f} x {name}"


def noise_checks(d: Design, result) -> list[Check]:
    """What encoder quantization does to the torque and the velocity estimate, from the simulation (the
    linearized loop's two analytic figures alongside, and the gains that drive the ripple when it is too
    large)."""
    spec, acc, summary = d.spec, d.spec.acceptance, result.summary
    white = noise.predicted_ripple(d)
    hunt = noise.hunting_ripple(d)
    out, driving = [], None
    for k, ax in enumerate(spec.axes):
        pp, rms, unit = summary["tau_ripple_pp"][k], summary["tau_ripple_rms"][k], ax.effort_unit
        if pp is None or rms is None:          # the run diverged (simulation.finite fails too)
            out.append(Check(f"noise.torque_ripple.{ax.name}", "not finite", "finite", False,
                             "acceptance.torque_ripple_max", "the simulated torque was not finite over the last second"))
            continue
        w = None if white is None else float(white[k])
        h, f = (None, None) if hunt is None else (float(hunt[0][k]), float(hunt[1][k]))
        figures = ("the loop has no stationary ripple (not stable)" if w is None or h is None else
                   f"analytic RMS {w:.3g} {unit} moving through counts (white quantization noise) to {h:.3g} {unit} "
                   f"hunting between two counts at {f:.0f} Hz")
        what = f"peak to peak over the last second (RMS {rms:.3g} {unit}; {figures})"
        if ax.torque_limit is None:
            out.append(Check(f"noise.torque_ripple.{ax.name}", pp, "info", True, "acceptance.torque_ripple_max",
                             what + "; the axis has no torque limit to judge it against"))
        else:
            limit = acc.torque_ripple_max * ax.torque_limit
            ok = pp <= limit
            detail = what + f"; limit {acc.torque_ripple_max:g} x the torque limit {ax.torque_limit:g} {unit}"
            if not ok and white is not None:
                if driving is None:
                    driving = noise.drivers(d, white)
                strong = [x for x in driving[k] if abs(x.elasticity) >= noise.ELASTICITY_MIN][:noise.DRIVERS_SHOWN]
                if strong:
                    detail += "; " + "; ".join(x.advice for x in strong)
            out.append(Check(f"noise.torque_ripple.{ax.name}", pp, f"<= {limit:.4g}", ok,
                             "acceptance.torque_ripple_max", detail))
        if w and h:
            out.append(Check(f"noise.prediction.{ax.name}", _regime(rms, w, h), "info", True, "sensors",
                             f"the simulated ripple RMS {rms:.3g} {unit} against the analytic figures: {w:.3g} (white "
                             f"noise, the axis moving through counts) and {h:.3g} (hunting between two counts at "
                             f"{f:.0f} Hz, standstill); well above both, something else than quantization (friction, "
                             "saturation) makes the ripple"))
    for k, ax in enumerate(spec.axes):
        err = summary["velocity_error_rms"][k]
        if err is None:
            out.append(Check(f"noise.velocity_error.{ax.name}", "not finite", "finite", False,
                             "sensors.estimator.bandwidth", "the velocity estimate's error was not finite"))
            continue
        limit = acc.velocity_error_max if acc.velocity_error_max is not None else \
            default_velocity_error(spec.sensors, spec.sample_time, k)
        out.append(Check(f"noise.velocity_error.{ax.name}", err, f"<= {limit:.4g}", err <= limit,
                         "acceptance.velocity_error_max" if acc.velocity_error_max is not None
                         else "sensors.estimator.bandwidth",
                         f"RMS of the {spec.sensors.estimator} estimate's error against the true velocity over the "
                         f"last second, in {ax.velocity_unit}"
                         + ("" if acc.velocity_error_max is not None else
                            " (default limit: a plain backward difference's, one count / (Ts sqrt 6))")))
    return out
