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
            (syncgen.structure.dense(): the step CasADi gives without syncgen's structure),
       (c)  a hand-written dense C step of the same law (benchmarks/c/dense_step.c),
     all compiled the same way (same compiler, -std=c99 -O2 -ffp-contract=off) into one harness,
     after checking that they give the same torques and next states as d.step evaluated by CasADi;
  2. instructions per step of the same, from valgrind --tool=callgrind --toggle-collect=bench_<impl>_step;
  3. the compiled validation simulation's throughput (steps/s) against a numpy loop of the same
     controller and plant (benchmarks/numpy_loop.py), whose trajectory is checked against the C one.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CSRC = HERE / "c"
sys.path.insert(0, str(HERE))

import syncgen  # noqa: E402
from syncgen import codegen, structure  # noqa: E402
from syncgen.cemit import real_literal  # noqa: E402
from syncgen.simulate import compile_sim  # noqa: E402
from syncgen.toolchain import find_cc  # noqa: E402

import numpy_loop  # noqa: E402

FLAGS = ("-std=c99", "-O2", "-ffp-contract=off")
IMPLS = ("sg", "sglaw", "cas", "casd", "dense")
LABELS = {"sg": "syncgen step", "sglaw": "syncgen kernel", "cas": "CasADi codegen", "casd": "CasADi codegen, dense law",
          "dense": "dense C"}
TOLERANCE = {"double": 1e-9, "float": 1e-4}   # relative to the largest |value| of the step
TORQUE_LIMIT = 2.0
TARGETS = {"n4": 1.0, "n64": 0.5, "sim": 1000.0}


def spec_text(n: int, mode: str, real: str) -> str:
    """A spec with the paper's gains: n axes of inertia 1e-3, Hadamard T, C 250, K 6.5, L 2500, DOB 2500."""
    axes = "\n".join(f"  - {{name: a{i}, inertia: 1.0e-3, torque_limit: {TORQUE_LIMIT}}}" for i in range(n))
    coupling = "alpha: 0.8" if mode == "coupled_error" else "lambda: 0.8"
    return f"""syncgen: 1
name: sg
description: benchmark, {n} axes, {mode}, {real}
sample_time: 28.5e-6
real: {real}
axes:
{axes}
disturbance_observer: {{gain: 2500}}
coupling: {{mode: {mode}, matrix: hadamard, {coupling}}}
control:
  C: 250
  law: {{type: linear, K: 6.5}}
  observer_gain: 2500
"""


@dataclass
class Config:
    mode: str
    n: int
    real: str
    dir: Path
    design: object = None
    exe: Path | None = None
    check: dict = field(default_factory=dict)
    ns: dict = field(default_factory=dict)        # impl -> list of ns/step, one per repetition
    ir: dict = field(default_factory=dict)        # impl -> instructions per step
    error: str | None = None

    @property
    def key(self) -> str:
        return f"{self.mode}_{self.n}_{self.real}"

    @property
    def nx(self) -> int:
        return self.design.n_states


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


def measure_sim(cc: str, reps: int, np_steps: int, tmp: Path, spec_path: Path) -> dict:
    """Compiled validation simulation (wall time / its step count) against the numpy loop (per step)."""
    d = syncgen.design(syncgen.load_spec(spec_path))
    work = tmp / "sim"
    work.mkdir()
    exe = compile_sim(d, work, cc=cc)            # the project's own build of <name>_sim (strict flags, -O2)
    csv = work / "trace.csv"
    record_every = max(1, int(round(d.spec.simulation.record_interval / d.spec.sample_time)))
    walls, np_walls, pair, cpus, np_cpus, cpu_pair, steps, result = [], [], [], [], [], [], None, None
    numpy_loop.simulate(d, 50, record_every)             # warm (imports, caches)
    for _ in range(reps):                                # interleaved: C run, numpy run
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run([str(exe), str(csv)], capture_output=True, text=True, check=True)
        walls.append(time.perf_counter() - t0)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
        steps = json.loads(proc.stdout.strip().splitlines()[-1])["steps"]
        t0, c0 = time.perf_counter(), time.process_time()
        result = numpy_loop.simulate(d, np_steps, record_every)
        np_walls.append(time.perf_counter() - t0)
        np_cpus.append(time.process_time() - c0)
        pair.append((steps / walls[-1]) / (np_steps / np_walls[-1]))
        if cpus[-1] > 0:
            cpu_pair.append((steps / cpus[-1]) / (np_steps / np_cpus[-1]))
    wall = statistics.median(walls)
    np_wall = statistics.median(np_walls)

    # the numpy loop is the same closed loop: its recorded positions match the C simulation's CSV
    data = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    n = d.spec.n
    rows = result["rows"]
    q_c = data[:len(rows), 1 + n:1 + 2 * n]
    q_np = np.array([q for _, q in rows])
    traj_err = float(np.max(np.abs(q_c - q_np)))
    sim_rate = steps / wall
    np_rate = np_steps / np_wall
    return {"spec": spec_path.name, "steps": steps, "wall_s": wall, "walls": walls, "steps_per_s": sim_rate,
            "ns_per_step": 1e9 * wall / steps, "numpy_steps": np_steps, "numpy_wall_s": np_wall,
            "numpy_steps_per_s": np_rate, "numpy_us_per_step": 1e6 * np_wall / np_steps, "numpy_walls": np_walls,
            "ratio": statistics.median(pair), "ratios": pair, "cpu_s": cpus, "numpy_cpu_s": np_cpus,
            "cpu_ratio": statistics.median(cpu_pair) if cpu_pair else None,
            "trajectory_max_abs_diff": traj_err, "trajectory_rows_compared": len(rows),
            "trajectory_ok": traj_err <= 1e-12 * max(1.0, float(np.max(np.abs(q_c))))}


# ------------------------------------------------------------------------------------------------ report

def _fmt_ratio(r: float | None) -> str:
    return "n/a" if r is None or not math.isfinite(r) else f"{r:.2f}x"


def median_ns(cfg: Config, impl: str) -> float | None:
    return statistics.median(cfg.ns[impl]) if cfg.ns.get(impl) else None


def paired_ratio(cfg: Config, num: str, den: str) -> float | None:
    """Median over the repetitions of num/den measured in the same repetition (back to back): robust
    against the machine's load changing between repetitions."""
    u, v = cfg.ns.get(num), cfg.ns.get(den)
    if not u or not v:
        return None
    return statistics.median(a / b for a, b in zip(u, v))


def report(cfgs: list[Config], sim: dict | None, meta: dict) -> tuple[str, dict]:
    out = []
    out.append(f"## syncgen step benchmark ({meta['date']})\n")
    out.append(f"{meta['machine']}; load average {meta['load_before']} before the run, {meta.get('load_after')} "
               f"after; {meta['cc_version']}; flags `{' '.join(FLAGS)}`; CasADi {ca.__version__}; "
               f"{meta['reps']} interleaved repetitions of ~{meta['ms']:g} ms per implementation "
               f"({'thread CPU time' if meta['clock'] == 'cpu' else 'wall time'}), medians; "
               f"instructions from callgrind over {meta['count_steps']} steps.\n")
    out.append("Times in ns per step (median over the repetitions); time ratios are the median of the ratios "
               "measured within each repetition (back to back); instructions per step (Ir) from callgrind. "
               "a = syncgen `sg_step` (public API, with its finite checks), a' = syncgen kernel only "
               "(`sg__law` + state copy), b = CasADi CodeGenerator `step` of the same design (+ state copy), "
               "b0 = CasADi CodeGenerator of the law designed with dense matrix products (`syncgen.structure.dense()`, "
               "+ state copy), c = hand-written dense C.\n")
    head = ("| mode | real | n | a ns | a' ns | b ns | b0 ns | c ns | a/b | a'/b | a/b0 | a/c | a Ir | a' Ir | b Ir | "
            "b0 Ir | c Ir | a/b Ir | a'/b Ir | a/b0 Ir | check (max rel err) |")
    out.append(head)
    out.append("|" + "|".join(["---"] * (head.count("|") - 1)) + "|")
    ratios = {}
    for cfg in cfgs:
        if cfg.error and not cfg.ns:
            out.append(f"| {cfg.mode} | {cfg.real} | {cfg.n} | {cfg.error.splitlines()[0][:80]} |")
            continue
        ns = {i: median_ns(cfg, i) for i in IMPLS}
        ir = {i: cfg.ir.get(i) for i in IMPLS}

        def r(u, v):
            return u / v if u is not None and v else None

        def t(num, den):
            return paired_ratio(cfg, num, den)

        chk = cfg.check.get("max_rel_error", {})
        check_txt = (("ok " if cfg.check.get("passed") else "FAIL ")
                     + f"{max(chk[i] for i in IMPLS):.1e}" if chk else "n/a")
        fmt_ns = lambda v: "n/a" if v is None else f"{v:.1f}"          # noqa: E731
        fmt_ir = lambda v: "n/a" if v is None else f"{v:.0f}"          # noqa: E731
        out.append(f"| {cfg.mode} | {cfg.real} | {cfg.n} | {fmt_ns(ns['sg'])} | {fmt_ns(ns['sglaw'])} | "
                   f"{fmt_ns(ns['cas'])} | {fmt_ns(ns['casd'])} | {fmt_ns(ns['dense'])} | {_fmt_ratio(t('sg', 'cas'))} | "
                   f"{_fmt_ratio(t('sglaw', 'cas'))} | {_fmt_ratio(t('sg', 'casd'))} | {_fmt_ratio(t('sg', 'dense'))} | "
                   f"{fmt_ir(ir['sg'])} | {fmt_ir(ir['sglaw'])} | {fmt_ir(ir['cas'])} | {fmt_ir(ir['casd'])} | "
                   f"{fmt_ir(ir['dense'])} | {_fmt_ratio(r(ir['sg'], ir['cas']))} | "
                   f"{_fmt_ratio(r(ir['sglaw'], ir['cas']))} | {_fmt_ratio(r(ir['sg'], ir['casd']))} | {check_txt} |")
        ratios[cfg.key] = {"time": t("sg", "cas"), "time_kernel": t("sglaw", "cas"),
                           "ir": r(ir["sg"], ir["cas"]), "ir_kernel": r(ir["sglaw"], ir["cas"]),
                           "time_vs_casd": t("sg", "casd"), "time_kernel_vs_casd": t("sglaw", "casd"),
                           "ir_vs_casd": r(ir["sg"], ir["casd"]), "ir_kernel_vs_casd": r(ir["sglaw"], ir["casd"]),
                           "time_vs_dense": t("sg", "dense"), "ir_vs_dense": r(ir["sg"], ir["dense"])}
    out.append("")
    checked = [c for c in cfgs if c.check]
    if checked:
        sat = [c.check["saturated_fraction"] for c in checked]
        worst = {real: max((max(c.check["max_rel_error"][i] for i in IMPLS) for c in checked if c.real == real),
                           default=None) for real in ("double", "float")}
        out.append("Check before timing: 4 cases x 3 steps (fresh start, running, mixed started/enabled flags, "
                   f"saturation; {min(sat):.0%}-{max(sat):.0%} of the torques saturated) against d.step evaluated "
                   "by CasADi in double; error = max |difference| / max |reference| over tau and the next state; "
                   + "; ".join(f"{real}: worst {w:.1e} (tolerance {TOLERANCE[real]:g})" for real, w in worst.items()
                               if w is not None) + ".\n")
    spread = []
    for cfg in cfgs:
        for impl in IMPLS:
            v = cfg.ns.get(impl)
            if v and len(v) > 1:
                spread.append((max(v) - min(v)) / statistics.median(v))
    quart = []
    for cfg in cfgs:
        if cfg.ns.get("sg") and cfg.ns.get("cas") and len(cfg.ns["sg"]) >= 4:
            q1, _, q3 = statistics.quantiles([a / b for a, b in zip(cfg.ns["sg"], cfg.ns["cas"])], n=4)
            quart.append((q3 - q1) / paired_ratio(cfg, "sg", "cas"))
    if spread:
        out.append(f"Noise: spread (max-min)/median of the absolute times per cell: median {statistics.median(spread):.0%}, "
                   f"worst {max(spread):.0%}"
                   + (f"; interquartile range of the paired a/b ratios relative to their median: median "
                      f"{statistics.median(quart):.0%}, worst {max(quart):.0%}" if quart else "") + ".\n")

    if sim:
        out.append("### Validation simulation throughput\n")
        out.append("C run and numpy run alternate; C / numpy is the median of the per-pair ratios; the C wall "
                   "time is the whole process (start, CSV output of every recorded row, JSON summary).\n")
        out.append("| simulation | steps | wall (median) | steps/s | ns/step | numpy loop steps/s | numpy us/step | "
                   "C / numpy (wall) | C / numpy (CPU time) | trajectory check |")
        out.append("|---|---|---|---|---|---|---|---|---|---|")
        out.append(f"| `{sim['spec']}` compiled `_sim` vs numpy_loop.py | {sim['steps']} | {sim['wall_s'] * 1e3:.1f} ms "
                   f"| {sim['steps_per_s']:.3g} | {sim['ns_per_step']:.0f} | {sim['numpy_steps_per_s']:.3g} | "
                   f"{sim['numpy_us_per_step']:.1f} | {sim['ratio']:.0f}x | "
                   f"{'n/a' if sim['cpu_ratio'] is None else format(sim['cpu_ratio'], '.0f') + 'x'} | "
                   f"{'ok' if sim['trajectory_ok'] else 'MISMATCH'}: max abs q diff "
                   f"{sim['trajectory_max_abs_diff']:.1e} rad over {sim['trajectory_rows_compared']} rows |")
        out.append("")

    out.append("### Targets (issue 7)\n")
    verdicts = {}

    def target_rows(n, limit, label, suffix, against):
        rows = [(k, v) for k, v in ratios.items() if k.split("_")[-2] == str(n)]
        if not rows:
            out.append(f"- {label} {against}: not measured in this run")
            return
        for k, v in rows:
            tm = v["time" + suffix]
            ok = tm is not None and tm <= limit
            verdicts[f"{label} {against}:{k}"] = ok
            close = tm is not None and abs(tm - limit) <= 0.02 * limit
            f3 = lambda x: "n/a" if x is None else f"{x:.3f}x"          # noqa: E731
            out.append(f"- {label} {against}, {k.replace('_', ' ')}: time {f3(tm)} "
                       f"(kernel only {f3(v['time_kernel' + suffix])}), instructions {f3(v['ir' + suffix])} "
                       f"(kernel only {f3(v['ir_kernel' + suffix])}) -> {'reached' if ok else 'NOT reached'}"
                       + (" (within 2% of the target: inside the measurement noise)" if close else ""))

    for suffix, against in (("", "(b: CasADi CodeGenerator of the same design d.step)"),
                            ("_vs_casd", "(b0: CasADi CodeGenerator of the law with dense matrix products)")):
        target_rows(4, TARGETS["n4"], f"generated / CasADi at n=4 (target <= {TARGETS['n4']:g}x)", suffix, against)
        target_rows(64, TARGETS["n64"], f"generated / CasADi at n=64 Hadamard (target <= {TARGETS['n64']:g}x)",
                    suffix, against)
    if sim:
        ok = sim["ratio"] >= TARGETS["sim"]
        verdicts["sim"] = ok
        out.append(f"- simulation / numpy (target >= {TARGETS['sim']:g}x): {sim['ratio']:.0f}x -> "
                   f"{'reached' if ok else 'NOT reached'}")
    out.append("")
    results = {"meta": meta, "configs": [
        {"mode": c.mode, "n": c.n, "real": c.real, "ns_per_step_reps": c.ns, "ns_per_step_median":
         {i: median_ns(c, i) for i in IMPLS if c.ns.get(i)}, "instructions_per_step": c.ir, "check": c.check,
         "error": c.error} for c in cfgs], "ratios": ratios, "simulation": sim, "verdicts": verdicts}
    return "\n".join(out), results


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
