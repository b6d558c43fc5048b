"""verify's noise checks (a spec with a `sensors` section): the torque ripple that encoder quantization
leaves at steady state, with its linear prediction and the gains that drive it (noise.py), and the
velocity estimate's error, all from the validation simulation's summary."""

from __future__ import annotations

from ..spec.sensors import default_velocity_error
from ..synthesis.law import Design
from . import noise
from .result import Check


PREDICTION_FACTOR = 2.0     # a simulated ripple beyond this multiple of the prediction is not quantization's


def _figure(d: Design, k: int, found: list | None) -> str:
    """What the analytic figure of axis k is, in words."""
    if not noise.at_rest(d.spec):
        return "white quantization noise (count^2/12 per encoder) through the linearized loop: the axes move"
    mine = [h for h in (found or []) if h.torque_rms[k] > 0]
    if not found:
        return "no hunt: every encoder rests on a count (the reference puts the axes on one), no ripple"
    if not mine:
        return "no hunting encoder reaches this axis's torque"
    top = max(mine, key=lambda h: h.torque_rms[k])
    others = f", and {len(mine) - 1} more encoder(s) hunting" if len(mine) > 1 else ""
    return (f"at standstill {d.spec.axes[top.encoder].name}'s encoder hunts between two counts at "
            f"{top.frequency:.0f} Hz ({top.duty:.2f} of the time on the upper one, the position swinging "
            f"{top.amplitude:.3f} count; the relay's describing function in the linearized loop){others}")


def noise_checks(d: Design, result) -> list[Check]:
    """What encoder quantization does to the torque and the velocity estimate, from the simulation (the
    linearized loop's two analytic figures alongside, and the gains that drive the ripple when it is too
    large)."""
    spec, acc, summary = d.spec, d.spec.acceptance, result.summary
    predicted, found = noise.prediction(d)
    white = noise.white_ripple(d) if found is not None else None     # at rest: shown, not the prediction
    out, driving = [], None
    for k, ax in enumerate(spec.axes):
        pp, rms, unit = summary["tau_ripple_pp"][k], summary["tau_ripple_rms"][k], ax.effort_unit
        if pp is None or rms is None:          # the run diverged (simulation.finite fails too)
            out.append(Check(f"noise.torque_ripple.{ax.name}", "not finite", "finite", False,
                             "acceptance.torque_ripple_max", "the simulated torque was not finite over the last second"))
            continue
        p = None if predicted is None else float(predicted[k])
        figures = ("the loop has no stationary ripple (not stable)" if p is None else
                   f"predicted RMS {p:.3g} {unit}" + ("" if white is None else
                   f" at standstill; the white-noise figure, right while the axes move, {white[k]:.3g} {unit}"))
        what = f"peak to peak over the last second (RMS {rms:.3g} {unit}; {figures})"
        if ax.torque_limit is None:
            out.append(Check(f"noise.torque_ripple.{ax.name}", pp, "info", True, "acceptance.torque_ripple_max",
                             what + "; the axis has no torque limit to judge it against"))
        else:
            limit = acc.torque_ripple_max * ax.torque_limit
            ok = pp <= limit
            detail = what + f"; limit {acc.torque_ripple_max:g} x the torque limit {ax.torque_limit:g} {unit}"
            if not ok and predicted is not None:
                if driving is None:
                    driving = noise.drivers(d, predicted)
                strong = [x for x in driving[k] if abs(x.elasticity) >= noise.ELASTICITY_MIN][:noise.DRIVERS_SHOWN]
                if strong:
                    detail += "; " + "; ".join(x.advice for x in strong)
            out.append(Check(f"noise.torque_ripple.{ax.name}", pp, f"<= {limit:.4g}", ok,
                             "acceptance.torque_ripple_max", detail))
        if p is not None:
            ratio = f"{rms / p:.2f} x predicted" if p > 0 else "none predicted"
            beyond = p > 0 and rms > PREDICTION_FACTOR * p
            out.append(Check(f"noise.prediction.{ax.name}", ratio, "info", True, "sensors",
                             f"the simulated ripple RMS {rms:.3g} {unit}, the analytic {p:.3g} {unit}: "
                             + _figure(d, k, found)
                             + ("; more than twice the prediction: something other than the encoders' resolution "
                                "(friction, saturation, the reference's transients) makes the ripple" if beyond else "")))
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
