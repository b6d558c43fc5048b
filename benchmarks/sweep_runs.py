#!/usr/bin/env python3
"""Sweep throughput: runs per second without a trace (the simulation computes its own metrics) against the
traced runs of before, on the same seed; then the whole `syncgen verify --sweep N` command, timed.

    .venv/bin/python benchmarks/sweep_runs.py [--runs 1000] [--spec specs/paper4_coupled_error.yaml]

Prints, for each way: the sweep's wall time, runs per second, the pass rate and the worst score (they must be
the same: the untraced metrics equal the trace's, tests/test_sim_metrics.py); and where a run's time goes
(the compiled simulation alone, with and without its CSV, against a whole run through run_sim). The traced
way is today's engine with `traceless` answering False, as the sweep ran before. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from syncgen.check import sweep as sweep_mod              # noqa: E402
from syncgen.check.simulate import compile_sim, run_sim  # noqa: E402
from syncgen.spec import load                             # noqa: E402
from syncgen.synthesis.law import design                  # noqa: E402


def _sweep(d, exe, runs: int, traced: bool):
    original = sweep_mod.traceless
    if traced:
        sweep_mod.traceless = lambda _d: False
    try:
        return sweep_mod.sweep(d, exe, runs)
    finally:
        sweep_mod.traceless = original


def _mean_time(fn, repeat: int = 20) -> float:
    t0 = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - t0) / repeat


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--spec", default=str(ROOT / "specs" / "paper4_coupled_error.yaml"))
    args = ap.parse_args()
    spec = load(args.spec)
    d = design(spec)
    print(f"{Path(args.spec).name}: {spec.n} axes, {spec.simulation.duration:g} s at Ts = {spec.sample_time:g} s "
          f"({int(round(spec.simulation.duration / spec.sample_time)) + 1} steps a run); {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        exe = compile_sim(d, Path(tmp))
        csv = Path(tmp) / "o.csv"
        per = {"simulation, CSV written": _mean_time(lambda: subprocess.run([str(exe), str(csv)], capture_output=True)),
               "simulation, --no-trace": _mean_time(lambda: subprocess.run([str(exe), "--no-trace"], capture_output=True)),
               "run_sim, traced (parse, metrics in numpy)": _mean_time(lambda: run_sim(d, exe)),
               "run_sim, trace=False": _mean_time(lambda: run_sim(d, exe, trace=False))}
        print("one run, mean of 20, one at a time:")
        for what, sec in per.items():
            print(f"  {what:45s} {sec * 1e3:7.1f} ms")
        results = {}
        for label, traced in (("traced (before)", True), ("no trace", False)):
            t0 = time.perf_counter()
            r = _sweep(d, exe, args.runs, traced)
            wall = time.perf_counter() - t0
            results[label] = r
            print(f"sweep of {args.runs}, {label:16s}: {wall:6.1f} s wall, {args.runs / wall:6.1f} runs/s, "
                  f"pass rate {r.pass_rate:.3f}, worst score {r.worst_score:.6g} (run {r.scores.index(r.worst_score)}), "
                  f"{r.backend}", flush=True)
        a, b = results.values()
        print(f"same scores run by run: {a.scores == b.scores}; same figures: {a.figures == b.figures}")
    t0 = time.perf_counter()
    proc = subprocess.run([str(ROOT / ".venv" / "bin" / "syncgen"), "verify", args.spec, "--sweep", str(args.runs),
                           "--json"], capture_output=True, text=True)
    print(f"`syncgen verify {Path(args.spec).relative_to(ROOT) if Path(args.spec).is_relative_to(ROOT) else args.spec} "
          f"--sweep {args.runs}`: {time.perf_counter() - t0:.1f} s wall (exit {proc.returncode})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
