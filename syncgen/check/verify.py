"""`syncgen verify`: every check with its figure, threshold and verdict.

Checks, in order: static (conditioning, alpha's distance from a singular Omega, observer
discretization and separation), the stability certificate, compiled (strict C99 with the system
compiler; the C step, and with sensors <name>_step_counts, equal to the CasADi function:
equivalence.py), simulated (the validation simulation against the spec's `acceptance`; with sensors
the quantization noise checks of noisecheck.py), the fault tolerance of coupled control, and the
optional sweep and gain map.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np

from ..synthesis.law import COND_WARN, Design, design
from ..emit import codegen
from ..spec.model import STEADY_WINDOW, TASK_MODES, Law, Mode, Spec
from ..toolchain.cc import CompileError, find_cc
from .dynamicscheck import dynamics_checks
from . import certify, metrics, sweep as _sweep
from .equivalence import equivalence as _equivalence
from . import margins as _margins
from .chatter import chatter_checks
from .margincheck import margin_checks, resonance_checks
from .noisecheck import noise_checks
from . import supervision
from .result import Check, Report
from .simulate import compile_sim, run_sim

DISCRETIZATION_MAX = 0.5      # l Ts: the observer pole exp(-l Ts) must be well inside the unit circle
SEPARATION_MIN = 2.0          # observer gain / fastest loop gain (C or K)
ALPHA_MARGIN_MIN = 2.0        # alpha may grow or shrink by this factor before Omega turns singular
SAMPLE_TIME_MARGIN_MIN = 2.0  # the largest stable sample time / the spec's
FAULT_BAND_DEFAULT = 1e-3     # rad: "back on track" when acceptance sets no steady_state_error_max


def static_checks(d: Design) -> list[Check]:
    """The checks of the design alone: conditioning, alpha's distance from a singular Omega, the observers'
    discretization and separation."""
    spec = d.spec
    out = []
    for r in d.regularity:
        label = r.label.split(" ")[0]
        out.append(Check(f"conditioning.{label}", r.cond, f"<= {COND_WARN:g}", r.cond <= COND_WARN, r.path,
                         f"rank {r.rank}/{r.n}, singular values {r.sigma_min:.3g}..{r.sigma_max:.3g}"))
    if d.is_task:
        tc = d.task_check
        where = ", ".join(f"{ax.name} = {v:.4g}" for ax, v in zip(spec.axes, tc.worst_at))
        detail = ("J = task.matrix is constant" if tc.linear else
                  f"worst of {tc.grid_points} grid points over the domain, at {where}; det J keeps one sign; "
                  + (f"{tc.proof}; " if tc.proof else "") +
                  f"run-time threshold on |det J| / (|J|_F / sqrt n)^n: {tc.regularity_min:.3g}")
        out.append(Check("conditioning.J", tc.worst_cond, f"<= {COND_WARN:g}", tc.worst_cond <= COND_WARN,
                         "task.matrix" if tc.linear else "task.domain", detail))
    if spec.coupling.mode in (Mode.COUPLED_ERROR, Mode.TASK_COUPLED_ERROR):
        # how far alpha is, as a factor up or down, from one that makes Omega singular (below the chosen
        # alpha, Omega has a negative eigenvalue: regular, and e_c = 0 still means e = 0)
        near = min(max(s, 1.0 / s) for s in d.omega_singular_scales) if d.omega_singular_scales else math.inf
        alpha = spec.coupling.alpha
        scalar = all(v == alpha[0] for v in alpha)
        nearest_first = sorted(d.omega_singular_scales, key=lambda s: max(s, 1.0 / s))
        listed = ", ".join((f"alpha = {s * alpha[0]:.4g}" if scalar else f"{s:.4g} x alpha")
                           for s in nearest_first[:8])
        more = f" and {len(d.omega_singular_scales) - 8} more" if len(d.omega_singular_scales) > 8 else ""
        detail = ("no alpha > 0 makes Omega singular" if math.isinf(near)
                  else f"Omega is singular at {listed}{more} (from the negative real eigenvalues of S T); "
                       f"the figure is the factor, up or down, from the chosen alpha to the nearest")
        out.append(Check("alpha.singularity_margin", near if math.isfinite(near) else "none",
                         f">= {ALPHA_MARGIN_MIN:g}", near >= ALPHA_MARGIN_MIN, "coupling.alpha", detail))
    ts = spec.sample_time
    loops = [("control", spec.control)] + ([("control.sync", spec.sync)] if spec.sync else [])
    gains = [("disturbance_observer", "disturbance_observer.gain", max(spec.dob_gain))] if spec.dob_gain else []
    gains += [(p, f"{p}.observer_gain", max(loop.observer_gain)) for p, loop in loops]
    for label, path, l in gains:
        out.append(Check(f"discretization.{label}", l * ts, f"l Ts <= {DISCRETIZATION_MAX:g}",
                         l * ts <= DISCRETIZATION_MAX, path,
                         f"observer pole exp(-l Ts) = {math.exp(-l * ts):.4f}"))
    for path, loop in loops:
        fastest = max(max(loop.C), max(loop.law.gain) if loop.law.type.value == "linear" else 0.0)
        observers = [min(loop.observer_gain)] + ([min(spec.dob_gain)] if spec.dob_gain else [])
        ratio = min(observers) / fastest
        out.append(Check(f"separation.{path}", ratio, f">= {SEPARATION_MIN:g}", ratio >= SEPARATION_MIN,
                         f"{path}.observer_gain", "slowest observer gain / fastest loop gain (C, K)"))
    return out


def _modes_text(modes, limit=4) -> str:
    parts = []
    for m in modes[:limit]:
        tc = f"tau {m.time_constant:.3g} s" if m.time_constant else "undamped"
        parts.append(f"|z|={m.magnitude:.9f} ({tc}) in {'+'.join(m.states)}")
    more = f" and {len(modes) - limit} more" if len(modes) > limit else ""
    return "; ".join(parts) + more


def _certificate(d: Design) -> list[Check]:
    """Spectral radius of the linearized discrete closed loop, and how far the design is from instability."""
    spec = d.spec
    law = spec.control.law.type
    scope = "" if law is Law.LINEAR and (spec.sync is None or spec.sync.law.type is Law.LINEAR) else (
        "linear part only (Psi inside its boundary layer, or its discontinuous part removed); "
        "not covered: the reaching phase; ")
    scope += "not covered: saturation, friction, coupling springs"
    out = []
    for label, scale in _margins.plants(spec):
        c = certify.certify(d, scale)
        bad = c.unstable + c.neutral
        if bad:
            detail = (f"{len(c.unstable)} unstable and {len(c.neutral)} neutral modes (|z| >= 1): "
                      + _modes_text(bad, limit=len(bad) if len(bad) <= 8 else 4))
        else:
            detail = "dominant: " + _modes_text(c.modes, limit=2)
        out.append(Check(f"stability.spectral_radius.{label}", c.spectral_radius, "< 1", c.stable, "sample_time",
                         f"{c.n_states} states; {detail}; {scope}"))
    limits = certify.stability_limits(spec)
    ts_max = limits["sample_time"]
    ratio = ts_max / spec.sample_time if ts_max else 0.0
    out.append(Check("stability.sample_time_margin", ratio, f">= {SAMPLE_TIME_MARGIN_MIN:g}",
                     ratio >= SAMPLE_TIME_MARGIN_MIN, "sample_time",
                     f"largest stable sample time {ts_max:.4g} s" if ts_max else "unstable at the spec's sample time"))
    for key, path in (("observer_gain_scale", "control.observer_gain"), ("dob_gain_scale", "disturbance_observer.gain")):
        if key == "dob_gain_scale" and not spec.dob_gain:
            continue
        f = limits[key]
        text = "none" if f is None else (f">= {f:g}" if f >= 1e4 else f"{f:.4g}")
        out.append(Check(f"stability.{key}", text, ">= 1", f is not None and f >= 1.0, path,
                         "largest factor on the observer gains that keeps the loop stable"))
    return out


def _one_loop(spec: Spec) -> str:
    """What losing an axis controller does in a mode with one loop, and what that mode can do about it."""
    mode = spec.coupling.mode.value
    observer = spec.sensors is not None and spec.sensors.estimator == "observer"
    left = ("disturbance compensation only (the disturbance observer's torque)" if spec.dob_gain else
            "disturbance compensation only (the sensors' observer's disturbance estimate)" if observer else
            "no torque at all (the spec has no disturbance_observer, so not even disturbance compensation)")
    text = f"mode {mode!r} has one loop: a lost axis controller leaves that axis with {left}; "
    if spec.coupling.mode in TASK_MODES:
        return text + ("the task modes have no redundant loop: no other controller takes over the lost axis, "
                       "so no loss is simulated")
    return text + "use coupled_control for redundancy"


def _fault_tolerance(d: Design, exe: Path) -> list[Check]:
    """Lose each axis's tracking controller in turn, in the compiled simulation: at the first event
    (or half-way), measured up to the step disturbance if that comes after the loss (metrics.Window).
    A check fails if the run is not finite, its final error is outside the band, or (given
    acceptance.recovery_time_max) it is not back within the band within that time."""
    spec = d.spec
    if spec.coupling.mode is not Mode.COUPLED_CONTROL:
        return [Check("fault_tolerance", "no redundancy", "info", True, "coupling.mode", _one_loop(spec))]
    sim = spec.simulation
    at = next((ev.at for ev in sim.events if ev.tracking is not None), sim.duration / 2)
    band = spec.acceptance.steady_state_error_max or FAULT_BAND_DEFAULT
    limit = spec.acceptance.recovery_time_max
    units = [ax.position_unit for ax in spec.axes]
    threshold = (f"<= {limit:g} s, " if limit is not None else "") + f"final <= {band:g}"
    out = []
    for k, ax in enumerate(spec.axes[:16]):
        r = run_sim(d, exe, loss=(k, at), tag=f".loss{k}")
        window = r.metrics.window
        figures = [metrics.event_figures(r.trace.t, np.abs(r.trace.e[:, j]), window, band)
                   for j in range(spec.n)]
        peaks = [-math.inf if p is None or math.isnan(p) else p for p, _ in figures]
        worst = int(np.argmax(peaks))
        peak = figures[worst][0]
        rec = [v for _, v in figures]
        recovery = None if any(v is None for v in rec) else max(rec)
        finals = [a.steady_state_error for a in r.metrics.axes]
        final = max(finals)
        ok = (bool(r.summary["finite"]) and final <= band
              and (limit is None or (recovery is not None and recovery <= limit)))
        end = float(r.trace.t[-1])
        late = [spec.axes[j].name for j, v in enumerate(rec) if v is None]
        unit, final_unit = units[worst], units[int(np.argmax(finals))]
        back = (f"back within {band:g} {unit} after {recovery:.3g} s"
                + (" (never outside it)" if recovery == 0 else "") if recovery is not None else
                f"not back within {band:g} {unit} ({', '.join(late)}) before {window.until} at {window.end:g} s")
        out.append(Check(f"fault_tolerance.{ax.name}", recovery if recovery is not None else "none", threshold, ok,
                         "acceptance.recovery_time_max" if limit is not None else "coupling.mode",
                         f"lost at {at:g} s; {window.text()}: peak error {_g(peak)} {unit}, {back}; "
                         f"final error {final:.3g} {final_unit} over the last second "
                         f"({max(0.0, end - STEADY_WINDOW):.4g} to {end:.4g} s)"))
    if spec.n > 16:
        out.append(Check("fault_tolerance.coverage", f"16 of {spec.n}", "info", True, "", "axes 0-15 simulated"))
    return out


def _g(value) -> str:
    return "none" if value is None else f"{value:.3g}"


def _recovery_acceptance(spec: Spec, m, limit: float) -> list[Check]:
    """acceptance.recovery_time per axis, from the spec's first event to the end of its window. No event:
    coupled_control holds the limit to every simulated loss (fault_tolerance); in another mode there is
    nothing to recover from (the loader refuses that; a caller that did not say the mode gets it here)."""
    path = "acceptance.recovery_time_max"
    if m.window is None:
        if spec.coupling.mode is Mode.COUPLED_CONTROL:
            return []
        return [Check("acceptance.recovery_time", "not applicable", f"<= {limit:g}", False, path,
                      f"simulation.events is empty and mode {spec.coupling.mode.value!r} simulates no loss: "
                      "there is no event to recover from; add an event or remove acceptance.recovery_time_max")]
    source = ("acceptance.steady_state_error_max" if spec.acceptance.steady_state_error_max is not None
              else "2% of |e(0)|")
    out = []
    for a in m.axes:
        unit = f" {a.unit}" if a.unit else ""
        band = f"{a.recovery_band:.3g}{unit} ({source})"
        back = (f"back within {band} after {a.recovery_time:.4g} s" if a.recovery_time is not None else
                f"not back within {band} before {m.window.until}")
        out.append(Check(f"acceptance.recovery_time.{a.name}", a.recovery_time if a.recovery_time is not None
                         else "none", f"<= {limit:g}", a.recovery_time is not None and a.recovery_time <= limit,
                         path, f"{m.window.text()}: {back}"))
    return out


def _simulated(d: Design, result) -> list[Check]:
    spec, acc, m = d.spec, d.spec.acceptance, result.metrics
    out = [Check("simulation.finite", "yes" if result.summary["finite"] else "no", "finite", result.summary["finite"]),
           Check("simulation.rejected_steps", result.summary["rejected_steps"], "== 0",
                 result.summary["rejected_steps"] == 0)]
    # the torque is saturated, so its peak cannot exceed the limit: what can fail is how long it sits there
    fractions = result.summary["saturated_fraction"]
    for k, ax in enumerate(spec.axes):
        if ax.torque_limit is not None:
            share = fractions[k]
            out.append(Check(f"simulation.saturation.{ax.name}", share, f"<= {acc.saturation_max:g}",
                             share <= acc.saturation_max, f"axes[{k}].torque_limit",
                             f"fraction of the last second's steps at which the {ax.effort_unit} command sat on "
                             f"its limit {ax.torque_limit:g} {ax.effort_unit} (peak |command| "
                             f"{m.max_abs_tau[k]:.4g}); a loop that limit-cycles between its limits fails here "
                             "(acceptance.saturation_max sets the limit)"))
    if spec.sensors is not None:
        out += noise_checks(d, result)
    out += chatter_checks(d, result)
    out += supervision.checks(spec, result.summary)
    halted = supervision.stopped(spec, result.summary)
    for key, figure in (("settling_time_max", "settling_time"), ("steady_state_error_max", "steady_state_error"),
                        ("peak_error_max", "peak_error")):
        limit = getattr(acc, key)
        if limit is None:
            continue
        if halted is not None and figure != "peak_error":
            out.append(_not_judged(f"acceptance.{figure}", f"acceptance.{key}", halted))
            continue
        for a in m.axes:
            value = getattr(a, figure)
            ok = value is not None and value <= limit
            out.append(Check(f"acceptance.{figure}.{a.name}", value if value is not None else "none",
                             f"<= {limit:g}", ok, f"acceptance.{key}",
                             f"the largest |e| {m.window.text()}" if figure == "peak_error" and m.window else ""))
    if acc.sync_error_max is not None:
        out += [_not_judged("acceptance.sync_error", "acceptance.sync_error_max", halted)] if halted is not None \
            else _sync_acceptance(spec, m, acc.sync_error_max)
    if acc.recovery_time_max is not None:
        out += _recovery_acceptance(spec, m, acc.recovery_time_max)
    return out


def _not_judged(name: str, path: str, halted: float) -> Check:
    """An acceptance figure of the last second in a run the supervisor stopped, as its fault event asked."""
    return Check(name, "not judged", "info", True, path,
                 f"the supervisor stopped the machine at {halted:.4g} s after the run's fault event: the figure "
                 "would describe a braked machine, not the design (supervision.trip_time and rest_time judge "
                 "this run)")


def _sync_acceptance(spec: Spec, m, limit: float) -> list[Check]:
    """The sync error as the mode defines it (metrics.py): the spread of the axes' errors, or in the
    task modes each sync component of T e_h; plain task mode synchronizes nothing: the limit cannot apply."""
    path, sync = "acceptance.sync_error_max", m.sync
    if m.sync_error is None:
        return [Check("acceptance.sync_error", "not applicable", f"<= {limit:g}", False, path,
                      f"mode {spec.coupling.mode.value!r} synchronizes no coordinates (no T), so there is no sync "
                      "error to hold to this limit: remove acceptance.sync_error_max, or use task_sync / "
                      "task_coupled_error with a T whose difference rows say what to synchronize")]
    if sync is None or sync.rows is None:
        unit = sync.units[0] if sync else ""
        return [Check("acceptance.sync_error", m.sync_error, f"<= {limit:g}", m.sync_error <= limit, path,
                      f"{sync.definition if sync else 'max_k e_k - min_k e_k'} over the last second"
                      + (f", in {unit}" if unit else ""))]
    return [Check(f"acceptance.sync_error.row{j}", v, f"<= {limit:g}", v <= limit, path,
                  f"|{name}| (row {j} of T times e_h) over the last second{', in ' + unit if unit else ''}")
            for j, name, unit, v in zip(sync.indices, sync.names, sync.units, m.sync_components)]


def _sweep_checks(d: Design, exe: Path, runs: int, seed: int | None, progress, scheduler: str | None,
                  cc: str | None) -> list[Check]:
    if not d.spec.simulation.uncertainty.ranges and d.spec.sweep is None:
        return [Check("robustness.sweep", "no ranges", "info", True, "simulation.uncertainty",
                      "the spec declares no uncertainty ranges: every run would be the nominal plant")]
    r = _sweep.sweep(d, exe, runs, seed=seed, progress=progress, scheduler=scheduler, cc=cc)
    worst = "; ".join(f"{k} {v:.3g}" if not isinstance(v, str) else f"{k}: {v}"
                      for k, v in r.worst_figures.items() if v is not None)
    gains = "".join(f"\n{k}: x{f:.4g}" for k, f in (r.worst_gains or {}).items())
    path = "simulation.uncertainty" + (", sweep.gains" if d.spec.sweep is not None else "")
    return [Check("robustness.pass_rate", r.pass_rate, "== 1", r.passed == r.runs, path,
                  f"{r.passed} of {r.runs} runs meet acceptance (seed {r.seed}); worst run at {r.worst_score:.3g} x "
                  f"its limit ({worst}); replay it with:\n{_sweep.plant_yaml(d, r.worst_plant)}"
                  + (f"\nand the gains (factors on the spec's):{gains}" if gains else ""))]


def _map_checks(d: Design, plot_dir: Path, scheduler: str | None, cc: str | None) -> list[Check]:
    """`verify --plot DIR`: the pass/fail map over the two gains of sweep.map, as DIR/<name>_gain_map.png."""
    if d.spec.sweep is None or d.spec.sweep.map is None:
        return [Check("robustness.gain_map", "no map", "info", True, "sweep.map",
                      "the spec declares no sweep.map: no gain map to draw")]
    from .sweepgain import gain_map
    from .sweepmap import write_map
    m = gain_map(d, scheduler=scheduler, cc=cc)
    written = write_map(d.spec, m, plot_dir)
    ranges = []
    for along, key, other in (("x", m.x, m.y), ("y", m.y, m.x)):
        at, lo, hi = m.pass_range(along)
        ranges.append(f"{key} passes from x{lo:.3g} to x{hi:.3g}" if lo is not None else f"no {key} passes")
        ranges[-1] += f" (at {other} x{at:.3g})"
    share = float(m.passed.mean())
    return [Check("robustness.gain_map", share, "info", True, "sweep.map",
                  f"{int(m.passed.sum())} of {m.passed.size} design points pass; nearest the nominal design, "
                  f"{'; '.join(ranges)}; wrote {written}")]


def verify(spec: Spec, sweep: int = 0, cc: str | None = None, seed: int | None = None, progress=None,
           scheduler: str | None = None, plot_dir: Path | None = None) -> Report:
    """Run every check on `spec`. Raises SpecError for an invalid spec, EnvironmentProblem without a compiler
    (or an unwritable `plot_dir`, or a Dask `scheduler` that cannot be reached). `scheduler`: run the sweep
    (and the gain map) on that Dask cluster; `plot_dir`: write the margins' Bode and Nyquist plots there, and
    the gain map of `sweep.map`."""
    t0 = time.perf_counter()
    if plot_dir is not None:
        from .simulate import check_outputs
        check_outputs(plot_dir=plot_dir)          # before the work, not after it
    d = design(spec)
    loops = _margins.margins(d)
    checks = static_checks(d) + _certificate(d) + margin_checks(d, loops) + resonance_checks(d, loops)
    if plot_dir is not None:
        from .marginplots import write_margin_plots
        written = write_margin_plots(spec.name, loops, Path(plot_dir))
        checks.append(Check("margins.plots", len(written), "info", True, "",
                            "Bode (L, S, T) and Nyquist plots of every loop: " + ", ".join(str(w) for w in written)))
    cc = cc or find_cc()
    with tempfile.TemporaryDirectory(prefix="syncgen-verify-") as tmp:
        tmp = Path(tmp)
        try:
            exe = compile_sim(d, tmp, codegen.render(d), cc=cc)
        except CompileError as exc:
            checks.append(Check("compile.strict_c99", "errors", "no warning", False, "", exc.output[:2000]))
            return Report(spec.source, tuple(checks), time.perf_counter() - t0)
        checks.append(Check("compile.strict_c99", "clean", "no warning", True, "",
                            f"{cc} -std=c99 -Wall -Wextra -Wpedantic -Werror"))
        checks += _equivalence(d, tmp)
        nominal = run_sim(d, exe)
        checks += _simulated(d, nominal) + dynamics_checks(d, nominal, cc=cc)
        checks += _fault_tolerance(d, exe)
        if sweep:
            checks += _sweep_checks(d, exe, sweep, seed, progress, scheduler, cc)
        if plot_dir is not None:
            checks += _map_checks(d, Path(plot_dir), scheduler, cc)
    return Report(spec.source, tuple(checks), time.perf_counter() - t0)
