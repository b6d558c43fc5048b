"""The validation simulation's throughput: the compiled `<name>_sim` against the numpy loop of the
same controller and plant (numpy_loop.py), run alternately, and the check that both trajectories agree.

Beside the simulation as built, three variants of its generated `_sim.c`, each with one more part
taken out, show where its time goes (they are bounds, not the simulation: only "as built" is the
target's figure):
  - no CSV rows: the recorded rows are not formatted or written (the header and summary still are);
  - and no tanh: also the 16 libm calls of the plant's smoothed Coulomb friction per step (RK4's
    4 stages x 4 axes), each `tanh(x)` replaced by its argument `x`, so the arithmetic stays;
  - controller alone: also the RK4 plant replaced by one explicit Euler step of the frictionless,
    springless plant (w += Ts tau / J, q += Ts w): the generated step, the measurement and the loop.
Each is the generated text with exact replacements; a replacement that does not match exactly once
fails the benchmark (the template changed), so a variant never silently measures the unmodified code."""

from __future__ import annotations

import json
import resource
import statistics
import subprocess
import time
from pathlib import Path

import numpy as np

import syncgen
from syncgen.emit import codegen
from syncgen.check.simulate import compile_sim

import numpy_loop


_NO_ROWS = ("if (k % RECORD_EVERY == 0 || k == STEPS) {", "if (0) {")
_NO_TANH = ("tanh(w[k] / COULOMB_WIDTH)", "(w[k] / COULOMB_WIDTH)")
_EULER = ("rk4(&plant, &broken, t, q, w, tau);",
          "(void)rk4; for (i = 0; i < N; i++) { w[i] += TS * tau[i] / plant.inertia[i]; q[i] += TS * w[i]; }")
VARIANTS = {"no CSV rows": (_NO_ROWS,), "no CSV rows, no tanh": (_NO_ROWS, _NO_TANH),
            "controller alone (Euler plant, no CSV rows)": (_NO_ROWS, _EULER)}


def _variant(text: str, replacements) -> str:
    for old, new in replacements:
        if text.count(old) != 1:
            raise RuntimeError(f"benchmark variant: {old!r} occurs {text.count(old)} times in the generated "
                               "_sim.c, not once (the template changed; update sim_throughput.VARIANTS)")
        text = text.replace(old, new)
    return text


def measure_sim(cc: str, reps: int, np_steps: int, tmp: Path, spec_path: Path) -> dict:
    """Compiled validation simulation (wall time / its step count) against the numpy loop (per step),
    and the variants of VARIANTS (same build, same steps)."""
    d = syncgen.design(syncgen.load_spec(spec_path))
    work = tmp / "sim"
    work.mkdir()
    files = codegen.render(d)
    exe = compile_sim(d, work, files, cc=cc)     # the project's own build of <name>_sim (strict flags, -O2)
    sim_c = f"{d.spec.name}_sim.c"
    variant_exes = {}
    for i, (label, replacements) in enumerate(VARIANTS.items()):
        vdir = work / f"variant{i}"
        vdir.mkdir()
        vfiles = dict(files)
        vfiles[sim_c] = _variant(files[sim_c].decode(), replacements).encode()
        variant_exes[label] = compile_sim(d, vdir, vfiles, cc=cc)
    variant_walls = {label: [] for label in VARIANTS}
    variant_pair = {label: [] for label in VARIANTS}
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
        for label, vexe in variant_exes.items():
            t0 = time.perf_counter()
            vproc = subprocess.run([str(vexe), str(work / "variant.csv")], capture_output=True, text=True, check=True)
            variant_walls[label].append(time.perf_counter() - t0)
            summary = json.loads(vproc.stdout.strip().splitlines()[-1])
            if summary["steps"] != steps or not summary["finite"]:
                raise RuntimeError(f"benchmark variant {label!r}: {summary}")
            variant_pair[label].append((steps / variant_walls[label][-1]) / (np_steps / np_walls[-1]))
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
            "trajectory_ok": traj_err <= 1e-12 * max(1.0, float(np.max(np.abs(q_c)))),
            "variants": [{"variant": label, "wall_s": statistics.median(variant_walls[label]),
                          "walls": variant_walls[label],
                          "ns_per_step": 1e9 * statistics.median(variant_walls[label]) / steps,
                          "ratio": statistics.median(variant_pair[label]), "ratios": variant_pair[label]}
                         for label in VARIANTS]}
