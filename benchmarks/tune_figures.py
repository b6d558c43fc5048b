#!/usr/bin/env python3
"""`syncgen tune`: what the tuner gives, measured in this run (nothing is asserted; it prints figures).

    .venv/bin/python benchmarks/tune_figures.py        # from the project root: a few minutes on 2 cores

1. The paper's rig (specs/paper4_coupled_error.yaml) tuned for Table 4's fastest settling time, 0.36 s:
   each axis's simulated settling time against it (target within +-10%), the tuned design's worst margins
   against the acceptance thresholds, and verify's verdict.
2. Synchronization pays off: specs/paper4_slow_tracking.yaml tuned at B and specs/paper4_slow_sync.yaml
   at B with the differences at 20 B; the integral over the transient (t from 0 to the step disturbance)
   of the spread max_k e_k - min_k e_k, for the tuned and for the original specs (target ratio >= 10x).
3. New machines (tests/machines/*.yaml) at the bandwidth a machine builder would ask for; an infeasible
   request is asked again just below the best bandwidth tune's screening finds, and the outcome printed
   (the screening predicts; verify may still refuse it, and then says why).
   Last, an infeasible request on purpose (the rig at 2000 Hz) and a refused one (a sliding law): the messages.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from syncgen import api
from syncgen.check import tune as T
from syncgen.check.margins import margins
from syncgen.errors import SyncgenError
from syncgen.spec.loader import loads
from syncgen.spec.model import DELAY_MARGIN_MIN, GAIN_MARGIN_MIN, PHASE_MARGIN_MIN, SENSITIVITY_PEAK_MAX

ROOT = Path(__file__).resolve().parent.parent
SPECS, MACHINES = ROOT / "specs", ROOT / "tests" / "machines"
RIG = SPECS / "paper4_coupled_error.yaml"
TABLE4_FASTEST = 0.36               # s, the paper's Table 4 (q1)
SLOW_B, SYNC_FACTOR = 0.5, 20.0     # Hz; section 2's sync spec asks settling_time_max 1.5 s
# section 3: what a machine builder would ask (Hz): [(bandwidth, sync bandwidth or None), ...], why
ASKS = {
    "gantry2_8khz_17bit": ([(20.0, None)], "servo gantry, 8 kHz"),
    "press3_float": ([(5.0, None)], "servo press, 2650 kg per rod"),
    "sync6": ([(20.0, None)], "direct-drive print units, 16 kHz"),
    "lift4_hoist": ([(1.0, None)], "18 kg m^2 drums under a truss"),
    "ypair_hydraulic": ([(2.0, 4.0)], "hydraulic, 1 kHz; sync loop twice the tracking"),
    "antenna2_double": ([(0.5, None), (0.7, None)], "7900 kg m^2 per pinion; 1.2 s settling asked"),
}
# section 1's thresholds (the defaults of acceptance; the rig's spec may set its own)
THRESHOLDS = SimpleNamespace(phase_margin_min=PHASE_MARGIN_MIN, gain_margin_min=GAIN_MARGIN_MIN,
                             delay_margin_min=DELAY_MARGIN_MIN, sensitivity_peak_max=SENSITIVITY_PEAK_MAX)
RETRY = 0.98                        # an infeasible ask is asked again at RETRY x the best feasible bandwidth


def load(path: Path):
    text = path.read_text()
    return loads(text, str(path)), text


def worst_margins(design) -> dict:
    loops = margins(design)
    return {"PM": min(m.phase_margin for m in loops),
            "GM": min(min(m.gain_margin, m.lower_gain_margin) for m in loops),
            "delay": min(m.delay_margin_samples for m in loops),
            "Ms": max(m.sensitivity_peak for m in loops), "loops": len(loops)}


def margin_line(design, acc=None) -> str:
    w, acc = worst_margins(design), acc or design.spec.acceptance
    ok = lambda good: "ok" if good else "FAILS"  # noqa: E731
    return (f"PM {w['PM']:.3g} deg (>= {acc.phase_margin_min:g}: {ok(w['PM'] >= acc.phase_margin_min)}), "
            f"GM {w['GM']:.3g} dB (>= {acc.gain_margin_min:g}: {ok(w['GM'] >= acc.gain_margin_min)}), "
            f"delay {w['delay']:.3g} samples (>= {acc.delay_margin_min:g}: {ok(w['delay'] >= acc.delay_margin_min)}), "
            f"Ms {w['Ms']:.3g} (<= {acc.sensitivity_peak_max:g}: {ok(w['Ms'] <= acc.sensitivity_peak_max)}); "
            f"worst of {w['loops']} loops")


def hz(p: float | None) -> str:
    return "-" if p is None else f"{T.bandwidth_of(p):.4g} Hz"


def spread_integral(spec) -> tuple[float, float]:
    """(integral of max_k e_k - min_k e_k over 0 <= t <= the step disturbance, that time)."""
    end = spec.simulation.plant.step_disturbance.at
    tr = api.simulate(spec).trace
    keep = tr.t <= end
    spread = tr.e[keep].max(axis=1) - tr.e[keep].min(axis=1)
    return float(np.trapezoid(spread, tr.t[keep])), end


def section1() -> None:
    print(f"## 1. The paper's rig at Table 4's fastest settling time ({TABLE4_FASTEST} s)\n")
    print(f"`syncgen tune {RIG.relative_to(ROOT)} --settling-time {TABLE4_FASTEST}`\n")
    spec, text = load(RIG)
    t0 = time.perf_counter()
    tuned = api.tune(spec, text, settling_time=TABLE4_FASTEST)
    c = tuned.choice
    print(f"tuned in {time.perf_counter() - t0:.1f} s: p = {c.p:.4g} rad/s, observers at {c.ratio_l:g} p, "
          f"estimator at {c.ratio_e:g} p; verify passed: {tuned.report.passed} ({len(tuned.report.checks)} checks)\n")
    sim = api.simulate(loads(tuned.text, str(RIG)))
    print("| axis | simulated settling time (s) | / 0.36 | within +-10% |\n|---|---|---|---|")
    for ax in sim.metrics.axes:
        st = ax.settling_time
        r = math.nan if st is None else st / TABLE4_FASTEST
        print(f"| {ax.name} | {'-' if st is None else f'{st:.4g}'} | {r:.3f} | {'yes' if abs(r - 1) <= 0.1 else 'NO'} |")
    print(f"\nworst margins of the tuned design: {margin_line(c.design, THRESHOLDS)} (the spec's own "
          f"acceptance.phase_margin_min: {spec.acceptance.phase_margin_min:g} deg)\n")


def section2() -> None:
    print(f"## 2. Synchronization pays off (B = {SLOW_B} Hz, sync at {SYNC_FACTOR:g} B)\n")
    rows = []
    for name, sync in (("paper4_slow_tracking", None), ("paper4_slow_sync", SYNC_FACTOR * SLOW_B)):
        path = SPECS / f"{name}.yaml"
        spec, text = load(path)
        print(f"`syncgen tune {path.relative_to(ROOT)} --bandwidth {SLOW_B}"
              + (f" --sync-bandwidth {sync:g}`" if sync else "`"))
        t0 = time.perf_counter()
        tuned = api.tune(spec, text, bandwidth=SLOW_B, sync_bandwidth=sync)
        c = tuned.choice
        print(f"  p = {c.p:.4g} rad/s, sync p = {'-' if c.p_sync is None else f'{c.p_sync:.4g} rad/s'}, "
              f"ratios {c.ratio_l:g} / {c.ratio_e:g}, verify passed: {tuned.report.passed}, "
              f"{time.perf_counter() - t0:.1f} s")
        rows.append((name, spread_integral(loads(tuned.text, str(path))), spread_integral(spec)))
    print("\n| spec | tuned: integral of spread (rad s) | original: integral of spread (rad s) | window |"
          "\n|---|---|---|---|")
    for name, (tuned_i, end), (orig_i, _) in rows:
        print(f"| {name} | {tuned_i:.4g} | {orig_i:.4g} | 0 <= t <= {end:g} s |")
    (_, (tt, _), (ot, _)), (_, (ts, _), (os_, _)) = rows
    print(f"\ntracking / sync: tuned {tt / ts:.3g}x (target >= 10x), original {ot / os_:.3g}x\n")


def run_tune(path: Path, bw: float, sync: float | None) -> tuple[str, float | None]:
    """Tune and print the outcome; returns (outcome, the best feasible pole of an infeasible request)."""
    spec, text = load(path)
    cmd = f"syncgen tune {path.relative_to(ROOT)} --bandwidth {bw:.4g}" + (f" --sync-bandwidth {sync:.4g}" if sync else "")
    t0 = time.perf_counter()
    try:
        tuned = api.tune(spec, text, bandwidth=bw, sync_bandwidth=sync)
    except T.Infeasible as exc:
        print(f"- `{cmd}`: **infeasible** ({time.perf_counter() - t0:.1f} s)\n  - message: {exc.message}\n"
              f"  - limit: {exc.limit}\n  - best: {hz(exc.best)}")
        return ("infeasible" if exc.best is not None else "infeasible, no best"), exc.best
    except T.TuneError as exc:
        print(f"- `{cmd}`: **refused** ({time.perf_counter() - t0:.1f} s): {exc.message}")
        return "refused", None
    except SyncgenError as exc:
        print(f"- `{cmd}`: **error** {type(exc).__name__} ({time.perf_counter() - t0:.1f} s): {exc.message}")
        return "error", None
    c, dt = tuned.choice, time.perf_counter() - t0
    failed = [ch.name for ch in tuned.report.checks if not ch.passed]
    print(f"- `{cmd}`: **tuned**, verify {'passed' if tuned.report.passed else 'FAILED: ' + ', '.join(failed)} "
          f"({len(tuned.report.checks)} checks; {dt:.1f} s)\n"
          f"  - p = {c.p:.4g} rad/s ({hz(c.p)}), sync p = {'-' if c.p_sync is None else f'{c.p_sync:.4g} rad/s'}, "
          f"observers at {c.ratio_l:g} p, estimator at {c.ratio_e:g} p, predicted settling {tuned.settling_time:.3g} s\n"
          f"  - nearest its threshold: {c.worst[0]} ({c.worst[1]:.3g}x)\n  - margins: {margin_line(c.design)}")
    return ("tuned, verify passed" if tuned.report.passed else "TUNED BUT VERIFY FAILED"), None


def section3() -> list[tuple]:
    print("## 3. New machines (tests/machines)\n")
    outcomes = []
    for path in sorted(MACHINES.glob("*.yaml")):
        asks, why = ASKS[path.stem]
        print(f"### {path.stem} ({why})\n")
        for bw, sync in asks:
            first, best = run_tune(path, bw, sync)
            retry = ""
            if best is not None:
                scale = RETRY * T.bandwidth_of(best) / bw
                retry = f"{scale * bw:.4g} Hz: " + run_tune(path, scale * bw, None if sync is None else scale * sync)[0]
            outcomes.append((path.stem, bw, sync, first, retry))
        print()
    print("### An infeasible and a refused request on purpose\n")
    run_tune(RIG, 2000.0, None)
    run_tune(SPECS / "paper4_sliding.yaml", 1.0, None)
    return outcomes


def main() -> int:
    print("# syncgen tune figures\n\n`.venv/bin/python benchmarks/tune_figures.py` (from the project root)\n")
    t0 = time.perf_counter()
    section1()
    section2()
    outcomes = section3()
    print("\n## Summary of section 3\n\n| machine | ask | outcome | just below the best feasible |\n|---|---|---|---|")
    for name, bw, sync, first, retry in outcomes:
        print(f"| {name} | {bw:g} Hz" + (f", sync {sync:g} Hz" if sync else "") + f" | {first} | {retry or '-'} |")
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
