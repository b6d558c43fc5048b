"""verify's noise checks (a spec with a `sensors` section): the torque ripple that encoder quantization
leaves at steady state, with its linear prediction and the gains that drive it (noise.py), and the
velocity estimate's error, all from the validation simulation's summary."""

from __future__ import annotations

from ..spec.sensors import default_velocity_error
from ..synthesis.law import Design
from . import noise
from .result import Check


def noise_checks(d: Design, result) -> list[Check]:
    """What encoder quantization does to the torque and the velocity estimate, from the simulation (the
    linearized loop's prediction alongside, and the gain that drives the ripple when it is too large)."""
    spec, acc, summary = d.spec, d.spec.acceptance, result.summary
    predicted = noise.predicted_ripple(d)
    out, driving = [], None
    for k, ax in enumerate(spec.axes):
        pp, rms = summary["tau_ripple_pp"][k], summary["tau_ripple_rms"][k]
        pred = None if predicted is None else float(predicted[k])
        pred_text = "no stationary value" if pred is None else f"{pred:.3g} {ax.effort_unit}"
        what = (f"peak to peak over the last second (RMS {rms:.3g} {ax.effort_unit}; white quantization noise "
                f"through the linearized loop predicts an RMS of {pred_text})")
        if ax.torque_limit is None:
            out.append(Check(f"noise.torque_ripple.{ax.name}", pp, "info", True, "acceptance.torque_ripple_max",
                             what + "; the axis has no torque limit to judge it against"))
        else:
            limit = acc.torque_ripple_max * ax.torque_limit
            ok = pp <= limit
            detail = what + f"; limit {acc.torque_ripple_max:g} x the torque limit {ax.torque_limit:g} {ax.effort_unit}"
            if not ok and pred is not None:
                if driving is None:
                    driving = noise.drivers(d, predicted)
                strong = [x for x in driving[k] if abs(x.elasticity) >= noise.ELASTICITY_MIN][:noise.DRIVERS_SHOWN]
                if strong:
                    detail += "; " + "; ".join(x.advice for x in strong)
            out.append(Check(f"noise.torque_ripple.{ax.name}", pp, f"<= {limit:.4g}", ok,
                             "acceptance.torque_ripple_max", detail))
        if pred:
            out.append(Check(f"noise.prediction.{ax.name}", rms / pred, "info", True, "sensors",
                             f"simulated ripple RMS / predicted ({rms:.3g} / {pred:.3g} {ax.effort_unit}): near 1 the "
                             "ripple is the quantization noise the linear analysis sees; well above 1 the loop "
                             "limit-cycles between counts (non-white quantization at standstill, friction)"))
    for k, ax in enumerate(spec.axes):
        err = summary["velocity_error_rms"][k]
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
