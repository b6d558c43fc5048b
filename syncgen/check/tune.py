"""`syncgen tune`: the gains of a linear-law design from a closed-loop requirement (docs/derivation.md,
"Tuning from a requirement"). The closed forms are in tunerules.py; this module searches and verifies.

The rules:
- **The error's poles.** With the equivalent-control observer the linear law is a PI on sigma, and with
  C = K = p every component of the control error decays as a critically damped double pole at -p:
  e(t) = e(0) (1 + p t) e^(-p t). Its 2% settling time is SETTLING_FACTOR / p, and the -3 dB bandwidth of
  the reference response p^2 / (s + p)^2 is BANDWIDTH_FACTOR p. In the modes with a sync loop the
  difference coordinates (the rows of T that sum to zero; in coupled_control, the sync loop) get their own
  pole p_s, from --sync-bandwidth.
- **The observers.** The equivalent-control observers are placed at r_L p_max and the disturbance
  estimator (the DOB, and the sensors' estimator) at r_e p_max, p_max the fastest pole. The ratios
  are searched over RATIOS_L x RATIOS_E, preferring the strongest disturbance rejection (the largest r_L,
  then the r_e in the order of RATIOS_E), and a pair is feasible when verify's static checks pass (the
  observers' discretization l Ts and separation), the certificate is stable, every axis's loop meets the
  margin thresholds, and the predicted quantization ripple fits the ripple budget.
- **The torque.** The step of the reference needs a_k |(T^-1 diag(p_i^2) T (ref(0) - q(0)))_k| at the
  first sample, plus the load and a sine reference's own a A (2 pi f)^2: within each torque limit.
- **The verdict is verify's.** The tuned spec is verified in full; a requirement no pair meets, or whose
  tuned spec fails verify, is infeasible, and tune names what limits it and the best requirement found
  that is feasible (by bisection on p).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..errors import SyncgenError
from ..spec.loader import loads
from ..spec.model import Law, Mode, Spec
from ..spec.rewrite import with_values
from ..synthesis.law import Design, design
from . import certify, margins, noise
from .margincheck import headroom, shortfalls
from .tunerules import (BANDWIDTH_FACTOR, SETTLING_FACTOR, axis_settling, bandwidth_of, difference_rows,
                        gain_values, peak_torque, pole, settling_of)

__all__ = ["BANDWIDTH_FACTOR", "SETTLING_FACTOR", "Choice", "Infeasible", "TuneError", "Tuned", "axis_settling",
           "bandwidth_of", "best_pole", "candidates", "difference_rows", "gain_values", "peak_torque", "pole",
           "screen", "settling_of", "summary", "tune"]   # the rules (tunerules.py) re-exported with the search
from .verify import static_checks

RATIOS_L = (300.0, 100.0, 30.0, 10.0, 3.0)        # equivalent-control observer / p, strongest first
RATIOS_E = (10.0, 30.0, 3.0, 100.0)               # disturbance estimator / p_max, in the order tried
SCREEN_FREQUENCIES = 800              # the screening's grid (verify uses margins.FREQUENCIES)
RIPPLE_PP_PER_RMS = 3.0               # the ripple budget is peak to peak; the prediction is an RMS
BISECTIONS = 8                        # steps of the search for the best feasible pole (a factor 2^(1/2^8))
VERIFY_TRIES = 4                      # screened designs verified in full before tune gives up
BEST_TRIES, BACKOFF = 3, 0.8          # an infeasible request: poles tried for the best that verifies


class TuneError(SyncgenError):
    """The request does not fit the spec (exit 2): a nonlinear law, --sync-bandwidth without a sync loop."""


class Infeasible(SyncgenError):
    """No gains meet the requirement (exit 1): `limit` says what limits it, `best` the best feasible pole."""

    exit_code = 1

    def __init__(self, message: str, limit: str, best: float | None):
        self.limit, self.best = limit, best
        super().__init__(message)


@dataclass(frozen=True)
class Choice:
    p: float                      # rad/s, the common mode's (or every coordinate's) pole
    p_sync: float | None          # rad/s, the difference coordinates'
    ratio_l: float
    ratio_e: float
    values: dict                  # spec path -> value, what tune writes
    spec: Spec
    design: Design
    worst: tuple[str, float]      # the margin figure nearest its threshold: (what, figure / threshold)
    ripple: np.ndarray | None     # predicted RMS per axis (sensors only)
    torque: np.ndarray            # predicted peak torque per axis


def check_request(spec: Spec, sync: bool) -> None:
    """Refuse what tune cannot do with this spec (TuneError, exit 2)."""
    for path, loop in (("control.law.type", spec.control), ("control.sync.law.type", spec.sync)):
        if loop is not None and loop.law.type is not Law.LINEAR:
            raise TuneError(f"tune places the poles of the linear law; the {loop.law.type.value} law's gains "
                            "are not tuned (tune a linear law, then change the law)", path, source=spec.source)
    if sync and not _has_sync(spec):
        raise TuneError(f"mode '{spec.coupling.mode.value}' has no difference coordinates of its own to tune "
                        "(--sync-bandwidth needs mode sync, task_sync or coupled_control)",
                        "coupling.mode", source=spec.source)


def _has_sync(spec: Spec) -> bool:
    return spec.coupling.mode in (Mode.SYNC, Mode.TASK_SYNC, Mode.COUPLED_CONTROL)


def _margin_slack(d: Design) -> tuple[bool, tuple[str, float], str]:
    """(every axis loop meets the thresholds at the nominal and the simulated inertia, the figure nearest its
    threshold, what falls short)."""
    acc = d.spec.acceptance
    worst, short = ("", math.inf), ""
    lins = {plant: margins.linearize(d, scale) for plant, scale in margins.plants(d.spec)}
    for (name, where, b, c), (plant, scale) in itertools.product(margins.directions(d)[:d.spec.n],
                                                                 margins.plants(d.spec)):
        m = margins.loop_margins(d, name, where, b, c, plant, scale, frequencies=SCREEN_FREQUENCIES,
                                 lin=lins[plant])
        for _, figure, ratio, _ in headroom(m, acc):
            if ratio < worst[1]:
                worst = (f"{name} {figure}", ratio)
        missed = shortfalls(m, acc)
        if not short and missed:
            short = f"{name} ({plant.replace('_', ' ')}): " + "; ".join(s for _, s in missed)
    return not short, worst, short


def candidates(spec: Spec, text: str, d0: Design, p: float, p_sync: float | None, limits: list[str]):
    """Every feasible ratio pair at pole p, as a Choice, in the order of preference; what ruled out the
    others is appended to `limits`."""
    most = spec.acceptance.settling_time_max
    each = axis_settling(spec, d0, p, p_sync)
    slowest = float(each.max()) if each is not None else settling_of(min(p, p_sync or p))
    if most is not None and slowest > most:
        limits.append(f"acceptance.settling_time_max: the loops at {p:.4g}"
                      + (f" and {p_sync:.4g}" if p_sync else "") + f" rad/s settle the slowest axis in "
                      f"{slowest:.4g} s, the spec allows {most:g} s: ask for a faster bandwidth")
        return
    torque_need = peak_torque(spec, d0, p, p_sync)      # the gains do not change it: once, before them
    over = [(ax.name, t, ax.torque_limit) for ax, t in zip(spec.axes, torque_need)
            if ax.torque_limit is not None and np.isfinite(t) and t > ax.torque_limit]
    if over:
        name, t, lim = max(over, key=lambda o: o[1] / o[2])
        limits.append(f"torque_limit: the reference's step at this bandwidth needs {t:.3g} on {name}, "
                      f"its limit is {lim:g}")
        return
    for ratio_l in RATIOS_L:
        for ratio_e in RATIOS_E if (spec.dob_gain is not None or spec.sensors is not None) else RATIOS_E[:1]:
            values = gain_values(spec, d0, p, p_sync, ratio_l, ratio_e)
            try:
                s = loads(with_values(text, values), spec.source)
                d = design(s, emit_c=False, check_domain=False)
            except SyncgenError as exc:
                limits.append(f"the gains leave the format's ranges ({exc.message})")
                continue
            static = [c for c in static_checks(d) if not c.passed]
            if static:
                limits.append(f"{static[0].path}: {static[0].name} {static[0].value:.4g}, needs {static[0].threshold}"
                              if not isinstance(static[0].value, str) else f"{static[0].path}: {static[0].name}")
                continue
            if not certify.certify(d).stable:
                limits.append(f"sample_time: unstable with the observers at {ratio_l:g} p and {ratio_e:g} p")
                continue
            ok, worst, short = _margin_slack(d)
            if not ok:
                limits.append(f"margins ({short})")
                continue
            ripple = None
            if s.sensors is not None:
                ripple, _ = noise.prediction(d)
                if ripple is None:
                    limits.append("no stationary ripple (the count path's loop is not stable)")
                    continue
                over = [(ax.name, RIPPLE_PP_PER_RMS * r, s.acceptance.torque_ripple_max * ax.torque_limit)
                        for ax, r in zip(s.axes, ripple) if ax.torque_limit is not None]
                over = [o for o in over if o[1] > o[2]]
                if over:
                    name, pp, lim = over[0]
                    limits.append(f"sensors: the encoders' ripple, about {pp:.3g} peak to peak on {name} with the "
                                  f"estimator at {values.get('sensors.estimator.bandwidth'):.4g}, exceeds the budget "
                                  f"{lim:.3g}")
                    continue
            yield Choice(p, p_sync, ratio_l, ratio_e, values, s, d, worst, ripple, torque_need)


def screen(spec: Spec, text: str, d0: Design, p: float, p_sync: float | None) -> tuple[Choice | None, str]:
    """The first feasible ratio pair at pole p (None, and what ruled out the last pair tried, if none is)."""
    limits: list[str] = []
    first = next(candidates(spec, text, d0, p, p_sync, limits), None)
    return first, (limits[-1] if limits else "")


@dataclass(frozen=True)
class Tuned:
    choice: Choice
    text: str                     # the tuned spec
    report: object                # verify's Report of it
    settling_time: float          # s, predicted: the slowest axis's (axis_settling), or the slowest pole's


def _what(p: float, settling: bool) -> str:
    return f"settling time {settling_of(p):.4g} s" if settling else f"bandwidth {bandwidth_of(p):.4g} Hz"


def binding(limits: list[str]) -> str:
    """What rules the ratio pairs out, in words: each distinct kind of limit once (the first ratio pair's
    wording), those within the format's ranges first (a pair outside them is the ratio's doing, not the
    requirement's)."""
    kinds: dict[str, str] = {}
    for text in limits:
        kinds.setdefault(text.split(" (")[0].split(":")[0], text)
    inside = [v for k, v in kinds.items() if not k.startswith("the gains leave")]
    shown = (inside or list(kinds.values()))[:3]
    return "; and ".join(shown) if shown else "nothing"


def best_pole(spec: Spec, text: str, d0: Design, p: float, p_sync: float | None) -> float | None:
    """The largest pole below p (the sync pole in proportion) that screens feasible, by halving then
    bisection on a log scale; None if none is within 2^-20 of p."""
    ratio = None if p_sync is None else p_sync / p
    feasible = lambda x: screen(spec, text, d0, x, None if ratio is None else ratio * x)[0] is not None  # noqa: E731
    lo = p / 2
    for _ in range(20):
        if feasible(lo):
            break
        lo /= 2
    else:
        return None
    hi = min(2 * lo, p)
    for _ in range(BISECTIONS):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if feasible(mid) else (lo, mid)
    return lo


def _attempt(spec: Spec, text: str, d0: Design, p: float, p_sync: float | None, settling: bool, verify,
             tries: int, limits: list[str]) -> tuple[Tuned | None, list | None]:
    """Verify up to `tries` screened designs at pole p: (the first that passes, None), or (None, the first
    one's failed checks; None if none screened feasible, `limits` then saying why)."""
    failed = None
    for k, choice in enumerate(candidates(spec, text, d0, p, p_sync, limits)):
        header = (f"tuned by syncgen tune: {_what(p, settling)} (p = {p:.4g} rad/s"
                  + (f", sync p = {p_sync:.4g} rad/s" if p_sync else "")
                  + f"; observers at {choice.ratio_l:g} p, estimator at {choice.ratio_e:g} p)")
        tuned = with_values(text, choice.values, header=header)
        report = verify(loads(tuned, spec.source))
        if report.passed:
            each = axis_settling(choice.spec, choice.design, p, p_sync)
            return Tuned(choice, tuned, report, settling_of(min(p, p_sync or p)) if each is None
                         else float(each.max())), None
        failed = failed or [c for c in report.checks if not c.passed]
        if k + 1 >= tries:
            break
    return None, failed


def best_verified(spec: Spec, text: str, d0: Design, p: float, p_sync: float | None, settling: bool,
                  verify) -> float | None:
    """The best pole below p whose tuned spec verifies: the best that screens feasible, then BACKOFF times
    less while verify refuses it, BEST_TRIES times at most (None if none does)."""
    x = best_pole(spec, text, d0, p, p_sync)
    for _ in range(BEST_TRIES):
        if x is None:
            return None
        x_sync = None if p_sync is None else p_sync * x / p
        if _attempt(spec, text, d0, x, x_sync, settling, verify, 2, [])[0] is not None:
            return x
        x *= BACKOFF
    return None


def tune(spec: Spec, text: str, p: float, p_sync: float | None = None, settling: bool = False,
         verify=None) -> Tuned:
    """The tuned spec for the pole p (and p_sync for the difference coordinates). `settling`: the request was
    a settling time (the messages say so). `verify(spec) -> Report`. Raises TuneError, Infeasible: its
    `best` is the largest pole below p found whose tuned spec verifies (None: none found)."""
    check_request(spec, p_sync is not None)
    d0 = design(spec, emit_c=False, check_domain=False)
    limits: list[str] = []
    tuned, failed = _attempt(spec, text, d0, p, p_sync, settling, verify, VERIFY_TRIES, limits)
    if tuned is not None:
        return tuned
    if failed is not None:
        what = (f"the gains for the requested {_what(p, settling)} pass the screening but fail verify: "
                + "; ".join(f"{c.name} ({c.value} {c.threshold})" for c in failed[:4])
                + (f" and {len(failed) - 4} more" if len(failed) > 4 else ""))
        limit = failed[0].path or failed[0].name
    else:
        limit = binding(limits)
        what = f"no gains meet the requested {_what(p, settling)}: limited by {limit}"
    slower = limit.startswith("acceptance.settling_time")      # a faster request is the way out, not a slower
    best = None if slower else best_verified(spec, text, d0, p, p_sync, settling, verify)
    tail = "" if slower else ("; nothing below it verifies either" if best is None else
                              f"; the best feasible found is {_what(best, settling)} (verified)")
    raise Infeasible(what + tail, limit, best)


def summary(t: Tuned) -> str:
    """The predicted figures and the constraint nearest its limit, for the terminal."""
    c, spec = t.choice, t.choice.spec
    lines = [f"tuned {spec.name}: C = K = {c.p:.4g} rad/s" + (f", sync {c.p_sync:.4g} rad/s" if c.p_sync else "")
             + f"; equivalent-control observer {c.ratio_l:g} x, disturbance estimator {c.ratio_e:g} x",
             f"  predicted settling time {t.settling_time:.4g} s (the slowest axis), bandwidth "
             f"{bandwidth_of(c.p):.4g} Hz"]
    loops = margins.margins(c.design)
    worst = min(loops, key=lambda m: m.phase_margin)
    lines.append(f"  margins (worst of {len(loops)} loops): PM {worst.phase_margin:.3g} deg, "
                 f"GM +{min(m.gain_margin for m in loops):.3g} / -{min(m.lower_gain_margin for m in loops):.3g} dB, "
                 f"delay {min(m.delay_margin_samples for m in loops):.3g} samples, "
                 f"Ms {max(m.sensitivity_peak for m in loops):.3g}")
    if c.ripple is not None:
        lines.append("  predicted quantization ripple (RMS): " + ", ".join(
            f"{ax.name} {r:.3g} {ax.effort_unit}" for ax, r in zip(spec.axes, c.ripple)))
    room = [(f"margins: {c.worst[0]}", c.worst[1])]
    for ax, need in zip(spec.axes, c.torque):
        if ax.torque_limit is not None and np.isfinite(need):
            room.append((f"torque_limit of {ax.name}: the reference's step needs {need:.3g} of {ax.torque_limit:g}",
                         ax.torque_limit / need if need > 0 else math.inf))
    if c.ripple is not None:
        for ax, r in zip(spec.axes, c.ripple):
            if ax.torque_limit is not None:
                budget = spec.acceptance.torque_ripple_max * ax.torque_limit
                room.append((f"ripple of {ax.name}: about {RIPPLE_PP_PER_RMS * r:.3g} p-p of {budget:.3g}",
                             budget / (RIPPLE_PP_PER_RMS * r) if r > 0 else math.inf))
    what, headroom = min(room, key=lambda r: r[1])
    lines.append(f"  limiting constraint: {what} (headroom {headroom:.3g}x)")
    lines.append(f"  verify: all {len(t.report.checks)} checks passed")
    return "\n".join(lines)
