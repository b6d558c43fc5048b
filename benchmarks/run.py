#!/usr/bin/env python3
"""syncgen performance benchmark (issue 7): one command, one table, every figure measured in this run.

    python benchmarks/run.py             # full: n = 2 4 8 16 64, coupled_error and coupled_control, double and float
    python benchmarks/run.py --quick     # n = 4 and 64, double only, fewer repetitions
    python benchmarks/run.py --help      # selection of n / modes / reals, repetitions, compiler, JSON output

What it measures (benchmarks/README.md has the details):
  1. ns per control step, median of interleaved repetitions, of
       (a)  syncgen's generated `<name>_step` (codegen.render(design(spec)), public API with its finite checks),
       (a') syncgen's straight-line kernel alone (the static `<name>__law` plus the state copy),
       (b)  CasADi's CodeGenerator output of the same function d.step, called through `step(arg, res, iw, w, mem)`,
       (b0) CasADi's CodeGenerator output of the law designed with dense matrix products
            (syncgen.synthesis.structure.dense(): the step CasADi gives without syncgen's structure),
       (c)  a hand-written dense C step of the same law (benchmarks/c/dense_step.c),
     all compiled the same way (same compiler, -std=c99 -O2 -ffp-contract=off) into one harness,
     after checking that they give the same torques and next states as d.step evaluated by CasADi;
  2. instructions per step of the same, from valgrind --tool=callgrind --toggle-collect=bench_<impl>_step;
  3. the compiled validation simulation's throughput (steps/s) against a numpy loop of the same
     controller and plant (benchmarks/numpy_loop.py), whose trajectory is checked against the C one,
     and of variants with the CSV rows, the friction's tanh calls and the RK4 plant taken out in turn.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi as ca
import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CSRC = HERE / "c"
sys.path.insert(0, str(HERE))

import syncgen  # noqa: E402
from syncgen.emit import codegen  # noqa: E402
from syncgen.synthesis import structure  # noqa: E402
from syncgen.emit.ctext import real_literal  # noqa: E402
from syncgen.toolchain import find_cc  # noqa: E402

from configs import FLAGS, IMPLS, TOLERANCE, TORQUE_LIMIT, Config, spec_text  # noqa: E402
from report import report  # noqa: E402
from sim_throughput import measure_sim  # noqa: E402

# ------------------------------------------------------------------------------------------------ build

def _c_vector(name: str, values, real: str) -> str:
    return f"static const breal {name}[BN] = {{ " + ", ".join(real_literal(v, real) for v in values) + " };\n"


def _c_matrix(name: str, M, real: str) -> str:
    rows = ",\n".join("    { " + ", ".join(real_literal(v, real) for v in row) + " }" for row in np.asarray(M))
    return f"static const breal {name}[BN][BN] = {{\n{rows}\n}};\n"


def cc_formulation(spec) -> str | None:
    """coupled_control: which signal feeds the tracking observer ("paper": its own output; "neutral_free": the
    whole applied acceleration). Specs of syncgen versions without the key have the paper's."""
    if spec.coupling.mode.value != "coupled_control":
        return None
    return getattr(spec.coupling, "formulation", None) or "paper"


def dense_params(d) -> str:
    """The numbers of the hand-written dense step, from the design (matrices and discrete gains)."""
    spec = d.spec
    real, n, ts = spec.real, spec.n, spec.sample_time
    names = [b.name for b in d.blocks]
    cc = spec.coupling.mode.value == "coupled_control"
    assert names == (["dob", "tracking", "sync"] if cc else ["dob", "coupled"]), names
    a = np.array([ax.inertia for ax in spec.axes])
    gd = np.array(d.gains["dob"])
    gz = np.array(d.gains[names[1]])
    out = [f"/* dense_params.h: {spec.coupling.mode.value}, {n} axes, {real}; written by benchmarks/run.py */\n",
           f"#define D_COUPLED_CONTROL {int(cc)}\n",
           f"#define D_CC_PAPER {int(cc_formulation(spec) == 'paper')}\n",
           _c_vector("D_A", a, real), _c_vector("D_GD", gd, real), _c_vector("D_TSG_D", ts * gd, real),
           _c_vector("D_G_Z", gz, real), _c_vector("D_TSG_Z", ts * gz, real),
           _c_vector("D_C", spec.control.C, real), _c_vector("D_K", spec.control.law.gain, real),
           _c_vector("D_LIMIT", [ax.torque_limit for ax in spec.axes], real)]
    if cc:
        gs = np.array(d.gains["sync"])
        out += [_c_matrix("D_T", d.T, real), _c_matrix("D_LTINV", spec.coupling.lam * np.linalg.inv(d.T), real),
                _c_vector("D_G_S", gs, real), _c_vector("D_TSG_S", ts * gs, real),
                _c_vector("D_C_S", spec.sync.C, real), _c_vector("D_K_S", spec.sync.law.gain, real)]
    else:
        out += [_c_matrix("D_G", d.G, real), _c_matrix("D_M", np.diag(a) @ d.G_inv, real),
                _c_matrix("D_GAINV", d.G @ np.diag(1.0 / a), real)]
    return "".join(out)


def prepare(cfg: Config) -> list[tuple[Path, Path]]:
    """Design the spec, write the three implementations' sources; returns the (source, object) pairs."""
    cfg.dir.mkdir(parents=True, exist_ok=True)
    d = syncgen.design(syncgen.loads_spec(spec_text(cfg.n, cfg.mode, cfg.real)))
    cfg.design = d
    files = codegen.render(d)
    for fname in ("sg.h", "sg.c"):
        (cfg.dir / fname).write_bytes(files[fname])
    gen = ca.CodeGenerator("cas_step", {"with_header": True, "casadi_real": cfg.real})
    gen.add(d.step)
    gen.generate(str(cfg.dir) + os.sep)
    with structure.dense():                  # the same law with every matrix product dense
        dd = syncgen.design(syncgen.loads_spec(spec_text(cfg.n, cfg.mode, cfg.real)), emit_c=False)
    sx_in = dd.step.sx_in()
    dstep = ca.Function("dstep", sx_in, dd.step.call(sx_in), dd.step.name_in(), dd.step.name_out())
    gen = ca.CodeGenerator("casd_step", {"with_header": True, "casadi_real": cfg.real})
    gen.add(dstep)
    gen.generate(str(cfg.dir) + os.sep)
    (cfg.dir / "dense_params.h").write_text(dense_params(d))
    sources = [cfg.dir / "sg.c", CSRC / "glue_syncgen.c", CSRC / "glue_syncgen_law.c", cfg.dir / "cas_step.c",
               CSRC / "glue_casadi.c", cfg.dir / "casd_step.c", CSRC / "glue_casadi_dense.c", CSRC / "dense_step.c",
               CSRC / "harness.c"]
    return [(src, cfg.dir / (src.stem + ".o")) for src in sources]


CLOCK = {"cpu": "CLOCK_THREAD_CPUTIME_ID", "wall": "CLOCK_MONOTONIC"}


def compile_one(cc: str, cfg: Config, src: Path, obj: Path, clock: str = "cpu") -> None:
    cmd = cc.split() + list(FLAGS) + [f"-DBENCH_CLOCK={CLOCK[clock]}", f"-DBENCH_REAL={cfg.real}", f"-DBN={cfg.n}", f"-DBNX={cfg.nx}",
                                      f"-I{cfg.dir}", f"-I{CSRC}", "-c", str(src), "-o", str(obj)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}\n{proc.stderr}")


def link(cc: str, cfg: Config, objs: list[Path]) -> None:
    exe = cfg.dir / "harness"
    # -z now: no lazy symbol binding inside the counted functions (callgrind)
    cmd = cc.split() + [str(o) for o in objs] + ["-Wl,-z,now", "-o", str(exe), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}\n{proc.stderr}")
    cfg.exe = exe


def build_all(cc: str, cfgs: list[Config], jobs: int, clock: str) -> None:
    work = []
    for cfg in cfgs:
        work += [(cfg, src, obj) for src, obj in prepare(cfg)]
    work.sort(key=lambda w: -w[1].stat().st_size)          # largest first: the n = 64 kernels
    with ThreadPoolExecutor(jobs) as pool:
        futures = {id(w): pool.submit(compile_one, cc, *w, clock) for w in work}
        failed = {}
        for w in work:
            try:
                futures[id(w)].result()
            except RuntimeError as exc:
                failed.setdefault(w[0].key, str(exc))
    for cfg in cfgs:
        if cfg.key in failed:
            cfg.error = "compile failed: " + failed[cfg.key]
            continue
        objs = [obj for c, _, obj in work if c is cfg]
        link(cc, cfg, objs)


# ------------------------------------------------------------------------------------------------ check

def check(cfg: Config) -> None:
    """Same inputs to every implementation and to d.step evaluated by CasADi (double): compare torques
    and next states. Cases: fresh start (bumpless path), running, mixed started/enabled flags, saturation."""
    d, n, nx, real = cfg.design, cfg.n, cfg.nx, cfg.real
    rng = np.random.default_rng(7)
    rnd = (lambda v: np.asarray(v, dtype=np.float32).astype(float)) if real == "float" else (lambda v: np.asarray(v, float))
    xscale = np.concatenate([np.full(n, 0.5)] + [np.full(n, 300.0)] * (nx // n - 1))
    cases = []
    for kind in ("fresh", "running", "mixed", "saturating"):
        x = np.zeros(nx) if kind == "fresh" else rng.uniform(-1, 1, nx) * xscale
        started = np.zeros(nx) if kind == "fresh" else (rng.integers(0, 2, nx).astype(float) if kind == "mixed"
                                                        else np.ones(nx))
        en = rng.integers(0, 2, n).astype(float) if kind == "mixed" else np.ones(n)
        es, ds = (0.05, 1.0) if kind == "saturating" else (2e-3, 0.05)
        steps = []
        for _ in range(3):
            ref = rng.uniform(-2, 2, n)
            dref = rng.uniform(-0.1, 0.1, n)
            steps.append(tuple(rnd(v) for v in (ref + rng.uniform(-es, es, n), dref + rng.uniform(-ds, ds, n),
                                                ref, dref)))
        cases.append((rnd(x), started, en, steps))
    lines = [f"{len(cases)} 3"]
    for x, started, en, steps in cases:
        lines.append(" ".join(repr(float(v)) for v in np.concatenate([x, started, en])))
        for s in steps:
            lines.append(" ".join(repr(float(v)) for v in np.concatenate(s)))
    proc = subprocess.run([str(cfg.exe), "check"], input="\n".join(lines) + "\n", capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"harness check failed: {proc.stderr}")
    got = {}
    for line in proc.stdout.splitlines():
        f = line.split()
        got[(f[0], int(f[1]), int(f[2]))] = (int(f[3]), np.array(f[4:4 + n], float), np.array(f[4 + n:], float))

    def rel(u, v):
        return float(np.max(np.abs(u - v)) / max(np.max(np.abs(v)), 1e-300))

    worst = {k: 0.0 for k in (*IMPLS, "sg~cas", "sg~casd", "sg~dense")}
    saturated = total = 0
    for c, (x, started, en, steps) in enumerate(cases):
        xr, sr = x.copy(), started.copy()
        for s, (q, dq, ref, dref) in enumerate(steps):
            tau_r, xn_r = (np.array(v, float).ravel() for v in d.step(xr, sr, en, q, dq, ref, dref))
            saturated += int(np.sum(np.abs(tau_r) >= TORQUE_LIMIT))
            total += n
            for impl in IMPLS:
                status, tau, xn = got[(impl, c, s)]
                if status != 0:
                    raise RuntimeError(f"{impl} returned status {status} in check case {c} step {s}")
                worst[impl] = max(worst[impl], rel(tau, tau_r), rel(xn, xn_r))
            for other in ("cas", "casd", "dense"):
                worst[f"sg~{other}"] = max(worst[f"sg~{other}"], rel(got[("sg", c, s)][1], got[(other, c, s)][1]))
            xr, sr = xn_r, np.ones(nx)
    cfg.check = {"max_rel_error": worst, "tolerance": TOLERANCE[real], "saturated_fraction": saturated / total,
                 "passed": all(worst[i] <= TOLERANCE[real] for i in IMPLS)}
    if not cfg.check["passed"]:
        cfg.error = "results differ: " + ", ".join(f"{k} {v:.2e}" for k, v in worst.items())


# ------------------------------------------------------------------------------------------------ measure

def time_steps(cfg: Config, reps: int, ms: float) -> None:
    proc = subprocess.run([str(cfg.exe), "time", str(reps), str(ms), *IMPLS], capture_output=True, text=True,
                          check=True)
    for line in proc.stdout.splitlines():
        impl, _, ns = line.split()
        cfg.ns.setdefault(impl, []).append(float(ns))


def count_instructions(cfg: Config, impl: str, steps: int, tmp: Path) -> tuple[Config, str, float]:
    out = tmp / f"callgrind.{cfg.key}.{impl}"
    cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", f"--toggle-collect=bench_{impl}_step",
           str(cfg.exe), "count", impl, str(steps)]
    subprocess.run(cmd, capture_output=True, text=True, check=True)
    total = None
    for line in out.read_text().splitlines():
        if line.startswith(("totals:", "summary:")):
            total = int(line.split()[1])
    out.unlink()
    return cfg, impl, total / steps


# ------------------------------------------------------------------------------------------------ main

def _load() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "n/a"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="n = 4 and 64, double only, 7 repetitions of ~5 ms")
    ap.add_argument("--n", type=int, nargs="+", help="axis counts (powers of two; default 2 4 8 16 64)")
    ap.add_argument("--modes", nargs="+", choices=("coupled_error", "coupled_control"),
                    default=["coupled_error", "coupled_control"])
    ap.add_argument("--reals", nargs="+", choices=("double", "float"), help="default: double float (quick: double)")
    ap.add_argument("--reps", type=int, help="timing repetitions per implementation (default 15, quick 7)")
    ap.add_argument("--ms", type=float, help="duration of one repetition in ms (default 10, quick 5)")
    ap.add_argument("--count-steps", type=int, default=100, help="steps counted under callgrind (default 100)")
    ap.add_argument("--no-callgrind", action="store_true", help="skip the instruction counts")
    ap.add_argument("--no-sim", action="store_true", help="skip the simulation throughput")
    ap.add_argument("--sim-spec", type=Path, default=ROOT / "specs" / "paper4_coupled_error.yaml",
                    help="spec of the validation simulation (default specs/paper4_coupled_error.yaml)")
    ap.add_argument("--numpy-steps", type=int, help="samples of the numpy loop (default 3500, quick 1750)")
    ap.add_argument("--cc", help="C compiler (default: $CC, cc, gcc or clang)")
    ap.add_argument("--clock", choices=("cpu", "wall"), default="cpu",
                    help="step timing clock: thread CPU time (default; preemption by other processes does not "
                         "count) or wall time")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="parallel compilations / callgrind runs")
    ap.add_argument("--json", type=Path, help="also write every figure (all repetitions) to this JSON file")
    ap.add_argument("--keep", action="store_true", help="keep the build folder (its path is printed)")
    args = ap.parse_args(argv)

    ns_list = args.n or ([4, 64] if args.quick else [2, 4, 8, 16, 64])
    reals = args.reals or (["double"] if args.quick else ["double", "float"])
    reps = args.reps or (7 if args.quick else 15)
    ms = args.ms or (5.0 if args.quick else 10.0)
    np_steps = args.numpy_steps or (1750 if args.quick else 3500)
    cc = args.cc or find_cc()
    if not args.no_callgrind and shutil.which("valgrind") is None:
        print("valgrind not found: skipping instruction counts", file=sys.stderr)
        args.no_callgrind = True
    cc_version = subprocess.run(cc.split() + ["--version"], capture_output=True, text=True).stdout.splitlines()[0]
    meta = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, "
            f"{platform.processor() or platform.platform()}", "cc": cc, "cc_version": cc_version,
            "flags": list(FLAGS), "casadi": ca.__version__, "syncgen": syncgen.__version__, "reps": reps, "ms": ms,
            "count_steps": args.count_steps, "load_before": _load(), "clock": args.clock}
    t_start = time.perf_counter()
    tmp = Path(tempfile.mkdtemp(prefix="syncgen-bench-"))
    try:
        cfgs = [Config(mode, n, real, tmp / f"{mode}_{n}_{real}") for mode in args.modes for real in reals
                for n in ns_list]
        log = lambda msg: print(f"[{time.perf_counter() - t_start:6.1f} s] {msg}", file=sys.stderr, flush=True)  # noqa: E731
        log(f"designing and compiling {len(cfgs)} configurations x {len(IMPLS)} implementations with {cc} ({args.jobs} jobs)")
        build_all(cc, cfgs, args.jobs, args.clock)
        log("checking that the implementations agree with d.step")
        for cfg in cfgs:
            if cfg.error is None:
                try:
                    check(cfg)
                except RuntimeError as exc:
                    cfg.error = str(exc)
            if cfg.error:
                log(f"  {cfg.key}: {cfg.error}")
        log("timing (sequential, nothing else running)")
        for cfg in cfgs:
            if cfg.error is None:
                time_steps(cfg, reps, ms)
        if not args.no_callgrind:
            log("counting instructions with callgrind")
            with ThreadPoolExecutor(args.jobs) as pool:
                futures = [pool.submit(count_instructions, cfg, impl, args.count_steps, tmp)
                           for cfg in cfgs if cfg.error is None for impl in IMPLS]
                for fut in futures:
                    cfg, impl, ir = fut.result()
                    cfg.ir[impl] = ir
        sim = None
        if not args.no_sim:
            log(f"simulation throughput: {args.sim_spec.name} compiled vs numpy loop")
            sim = measure_sim(cc, 5 if args.quick else 7, np_steps, tmp, args.sim_spec)
        meta["elapsed_s"] = round(time.perf_counter() - t_start, 1)
        meta["load_after"] = _load()
        if max(float(v) for v in (meta["load_before"] + " " + meta["load_after"]).split()) > (os.cpu_count() or 1):
            log("the machine was busy (load average above the CPU count): absolute times are noisy; "
                "the paired ratios and the instruction counts are the robust figures")
        text, results = report(cfgs, sim, meta)
        print(text)
        print(f"(whole run: {meta['elapsed_s']} s)")
        if args.json:
            args.json.write_text(json.dumps(results, indent=2) + "\n")
        if args.keep:
            print(f"build folder kept: {tmp}", file=sys.stderr)
        return 1 if any(c.error for c in cfgs) or (sim is not None and not sim["trajectory_ok"]) else 0
    finally:
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
