#!/usr/bin/env python3
"""Issue 20's figures in one run: the step for many axes as loops against the straight-line code, build time
and .c size at 256 axes, CasADi ratios at n = 4 and 64, and `syncgen verify --sweep 1000` on the rig.

    .venv/bin/python benchmarks/many_axes.py            # about 5 minutes on a 2-core machine
    .venv/bin/python benchmarks/many_axes.py --no-casadi --no-sweep

1. Cortex-M4F float (arm-none-eabi-gcc -O2, syncgen's footprint and QEMU count, syncgen.toolchain.target):
   code bytes and instructions per step of the loops (staged.py, from 16 axes) and of the straight-line code
   (`staged.straight()`), benchmark spec of configs.py (Hadamard T), n = 16, 64, 256.
2. x86 float, the same two builds: ns per `sg_step` (gcc -O2 -ffp-contract=off, thread CPU time, 4000 steps a
   repetition, 11 repetitions alternating the two programs; the ratio is the median of the paired ratios).
3. `syncgen build` wall time (the whole command: design, emission, footprint and QEMU count) and the .c size at
   n = 256 for every configuration mode with a Hadamard T (the task modes take at most 6 axes), and coupled
   control and coupled error with a dense T (random entries of two decimals around 8 I; held as one table of
   LU factors, staged.py).
4. benchmarks/run.py --quick and benchmarks/target_timing.py for n = 4 and 64 (CasADi's dense law, b0).
5. `syncgen verify --sweep 1000 specs/paper4_coupled_error.yaml`, wall time.
Nothing is asserted: the figures and the targets' verdicts are printed as measured.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import syncgen                                          # noqa: E402
from configs import spec_text                           # noqa: E402
from syncgen.emit import codegen                        # noqa: E402
from syncgen.synthesis import staged                    # noqa: E402
from syncgen.toolchain import target                    # noqa: E402

SYNCGEN = str(Path(sys.executable).parent / "syncgen")
HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "sg.h"
int main(int argc, char **argv) {
    int reps = atoi(argv[1]), k, r, i;
    static sg_state s;
    sg_real q[SG_N_AXES], dq[SG_N_AXES], ref[SG_N_AXES], dref[SG_N_AXES], tau[SG_N_AXES];
    struct timespec t0, t1;
    double acc = 0.0;
    sg_init(&s);
    for (r = 0; r < reps; r++) {
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t0);
        for (k = 0; k < 4000; k++) {
            for (i = 0; i < SG_N_AXES; i++) {
                q[i] = (sg_real)(1e-3 * ((k + 7 * i) % 11 - 5)); dq[i] = (sg_real)(0.05 * ((k + 3 * i) % 7 - 3));
                ref[i] = (sg_real)0; dref[i] = (sg_real)0;
            }
            (void)sg_step(&s, q, dq, ref, dref, tau);
            acc += (double)tau[0];
        }
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t1);
        printf("%.3f\n", ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / 4000.0);
    }
    fprintf(stderr, "%g\n", acc);
    return 0;
}
"""


def _build(n: int, mode: str, out: Path, straight: bool) -> Path:
    """The benchmark spec's build (float) into out, as loops or straight-line."""
    out.mkdir(parents=True)
    spec = syncgen.loads_spec(spec_text(n, mode, "float"), source="sg.yaml")
    if straight:
        with staged.straight():
            d = syncgen.design(spec)
    else:
        d = syncgen.design(spec)
    for name, data in codegen.render(d).items():
        (out / name).write_bytes(data)
    return out


def _x86(dirs: list[Path], reps: int = 11) -> list[float]:
    """ns per step of each build, repetitions alternating; returns the medians."""
    exes = []
    for d in dirs:          # the harness and the controller compiled together, as the benchmark's run.py does
        (d / "bench.c").write_text(HARNESS)
        exe = d / "bench"
        subprocess.run(["gcc", "-std=c99", "-O2", "-ffp-contract=off", f"-I{d}", d / "bench.c", d / "sg.c", "-o", exe,
                        "-lm"], check=True)
        exes.append(exe)
    times = [[] for _ in exes]
    for _ in range(reps):
        for i, exe in enumerate(exes):
            times[i].append(min(float(x) for x in subprocess.run([exe, "3"], capture_output=True, text=True,
                                                                 check=True).stdout.split()))
    return [statistics.median(t) for t in times], statistics.median(a / b for a, b in zip(times[0], times[1]))


def loops_against_straight(tmp: Path, sizes: list[int]) -> None:
    print("## 1-2. Loops against straight-line code (float, Hadamard T)\n")
    print("| mode | n | loops code B | straight code B | loops M4F instr/step | straight M4F instr/step | M4F ratio | "
          "loops x86 ns | straight x86 ns | x86 ratio (paired) |")
    print("|---" * 10 + "|")
    for mode in ("coupled_error", "coupled_control"):
        for n in sizes:
            dirs = [_build(n, mode, tmp / f"{mode}{n}{kind}", kind == "s") for kind in ("l", "s")]
            fps = [target.measure(d) for d in dirs]
            steps = [target.step_timing(d).instructions for d in dirs]
            (tl, ts), ratio = _x86(dirs)
            print(f"| {mode} | {n} | {fps[0].code} | {fps[1].code} | {steps[0]:.0f} | {steps[1]:.0f} | "
                  f"{steps[0] / steps[1]:.2f}x | {tl:.0f} | {ts:.0f} | {ratio:.2f}x |", flush=True)
    print("\nTargets: n = 64 float code <= 16 KB, n = 256 <= 32 KB; step at n = 64 within 1.15x of the straight-line "
          "code (x86 and target).\n")


def _dense_spec(n: int, mode: str = "coupled_control") -> str:
    rng = np.random.default_rng(1)
    T = np.eye(n) * 8 + rng.uniform(-1, 1, (n, n)).round(2)
    rows = "[" + ", ".join("[" + ", ".join(f"{v:g}" for v in row) + "]" for row in T) + "]"
    return spec_text(n, mode, "float").replace("matrix: hadamard", f"matrix: {rows}")


def build_times(tmp: Path, n: int = 256) -> None:
    print(f"## 3. `syncgen build` at n = {n} (float; the whole command, with footprint and QEMU count)\n")
    print("| configuration | wall s | .c bytes | step operations |")
    print("|---|---|---|---|")
    hadamard = "coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}"
    variants = [("tracking", spec_text(n, "coupled_error", "float").replace(hadamard, "coupling: {mode: tracking}")),
                ("sync", spec_text(n, "coupled_error", "float").replace(hadamard, "coupling: {mode: sync, matrix: hadamard}")),
                ("coupled_error", spec_text(n, "coupled_error", "float")),
                ("coupled_control", spec_text(n, "coupled_control", "float"))]
    variants += [("coupled_control, dense T", _dense_spec(n)), ("coupled_error, dense T", _dense_spec(n, "coupled_error"))]
    for label, text in variants:
        d = tmp / f"build_{label.replace(', ', '_').replace(' ', '_')}"
        d.mkdir()
        (d / "sg.yaml").write_text(text)
        t0 = time.perf_counter()
        proc = subprocess.run([SYNCGEN, "build", "sg.yaml", "-o", "out"], cwd=d, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode:
            print(f"| {label} | failed: {proc.stderr.strip()[:200]} | | |")
            continue
        ops = proc.stdout.splitlines()[1].split(":")[1].split(" arithmetic")[0].strip()
        print(f"| {label} | {wall:.1f} | {(d / 'out' / 'sg' / 'sg.c').stat().st_size} | {ops} |", flush=True)
    print("\nTargets: <= 10 s with a Hadamard T in every mode (the configuration modes: the task modes take at most "
          "6 axes), <= 60 s with a dense T in coupled control, a .c under 1 MB.\n")


def casadi_ratios(tmp: Path) -> None:
    print("## 4. Against CasADi's dense law (b0)\n")
    out = tmp / "run.json"
    subprocess.run([sys.executable, str(ROOT / "benchmarks" / "run.py"), "--quick", "--no-callgrind", "--json", str(out)],
                   check=True, capture_output=True)
    ratios = json.loads(out.read_text())["ratios"]
    for key in sorted(ratios):
        if key.startswith("coupled_error"):
            print(f"- x86 {key}: sg / b0 time {ratios[key]['time_vs_casd']:.2f}x")
    tt = tmp / "tt.json"
    subprocess.run([sys.executable, str(ROOT / "benchmarks" / "target_timing.py"), "--n", "4", "64", "--modes",
                    "coupled_error", "--json", str(tt)], check=True, capture_output=True)
    for c in json.loads(tt.read_text()):
        ir = c["instructions"]
        print(f"- Cortex-M4F {c['mode']} n = {c['n']} {c['real']}: a {ir['a']:.0f} instructions, b0 {ir['b0']:.0f}: "
              f"{ir['a'] / ir['b0']:.2f}x")
    print("\nTargets: M4F n = 4 float <= 0.8x b0; x86 n = 4 <= 0.9x and n = 64 <= 0.4x b0.\n")


def sweep() -> None:
    print("## 5. `syncgen verify --sweep 1000 specs/paper4_coupled_error.yaml`\n")
    t0 = time.perf_counter()
    proc = subprocess.run([SYNCGEN, "verify", "--sweep", "1000", str(ROOT / "specs" / "paper4_coupled_error.yaml")],
                          capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    lines = [ln for ln in proc.stdout.splitlines() if len(ln.split()) > 1 and ln.split()[1].startswith("robustness")]
    print(f"wall {wall:.1f} s (exit {proc.returncode})")
    for ln in lines:
        print(f"    {ln.strip()[:160]}")
    print("Target: <= 15 s on this 2-core machine, the same pass rate and worst case as the traced runs.\n")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[16, 64, 256])
    ap.add_argument("--no-casadi", action="store_true")
    ap.add_argument("--no-sweep", action="store_true")
    args = ap.parse_args()
    print(f"`{' '.join(['python', 'benchmarks/many_axes.py', *sys.argv[1:]])}`\n")
    with tempfile.TemporaryDirectory(prefix="syncgen-many-") as tmp:
        tmp = Path(tmp)
        loops_against_straight(tmp, args.n)
        build_times(tmp)
        if not args.no_casadi:
            casadi_ratios(tmp)
    if not args.no_sweep:
        sweep()
    return 0


if __name__ == "__main__":
    sys.exit(main())
