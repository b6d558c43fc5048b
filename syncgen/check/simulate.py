"""The compiled validation simulation: build it in a scratch folder, run it, read its trace."""

from __future__ import annotations

import json
import math
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..design.law import Design
from ..emit import codegen
from ..toolchain.cc import PORTABLE, STRICT, compile_c
from . import metrics


@dataclass(frozen=True)
class Trace:
    t: np.ndarray          # (m,)
    ref: np.ndarray        # (m, n)
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    status: np.ndarray     # (m,)
    e: np.ndarray          # (m, n): q - ref, or h(q) - h_ref in the task modes


@dataclass(frozen=True)
class SimResult:
    trace: Trace
    summary: dict          # from the simulation itself, computed at every sample
    metrics: metrics.Metrics
    csv: str


def read_csv(text: str, n: int, h=None) -> Trace:
    """The simulation's CSV; `h` (a casadi Function q -> h(q)) makes the errors task errors."""
    data = np.loadtxt(text.splitlines()[1:], delimiter=",", ndmin=2)
    ref, q, dq, tau = (data[:, 1 + i * n:1 + (i + 1) * n] for i in range(4))
    task = q if h is None else np.array(h.map(q.shape[0])(q.T)).T
    return Trace(data[:, 0], ref, q, dq, tau, data[:, -1].astype(int), task - ref)


def compile_sim(d: Design, workdir: Path, files: dict[str, bytes] | None = None, cc: str | None = None,
                opt: str = "-O2") -> Path:
    """Write the build into `workdir` and compile the simulation there (strict flags)."""
    files = files or codegen.render(d)
    for fname, data in files.items():
        (workdir / fname).write_bytes(data)
    exe = workdir / f"{d.spec.name}_sim"
    name = d.spec.name
    compile_c([workdir / f"{name}_sim.c", workdir / f"{name}.c"], exe, cc=cc,
              flags=STRICT + PORTABLE + (opt,))
    return exe


def plant_values(d: Design) -> dict[str, list[float]]:
    """The spec's true plant as the simulation's PLANT file orders it (true inertia, not scale)."""
    p = d.spec.simulation.plant
    return {"inertia": [ax.inertia * s for ax, s in zip(d.spec.axes, p.inertia_scale)],
            "viscous": list(p.viscous), "coulomb": list(p.coulomb), "load": list(p.load),
            "step_torque": list(p.step_disturbance.torque if p.step_disturbance else [0.0] * d.spec.n),
            "spring": [p.coupling_stiffness]}


def run_sim(d: Design, exe: Path, plant: dict | None = None, loss: tuple[int, float] | None = None,
            tag: str = "") -> SimResult:
    """Run a compiled simulation. `plant` replaces the spec's plant (keys of plant_values);
    `loss` = (axis, time) replaces the spec's events by the loss of that axis's tracking controller."""
    csv_path = exe.parent / f"{exe.name}{tag}.csv"
    args = [str(exe), str(csv_path)]
    if plant is not None or loss is not None:
        if plant is not None:
            plant_path = exe.parent / f"{exe.name}{tag}.plant"
            values = [v for key in ("inertia", "viscous", "coulomb", "load", "step_torque", "spring")
                      for v in plant[key]]
            plant_path.write_text(" ".join(repr(float(v)) for v in values) + "\n")
            args.append(str(plant_path))
        else:
            args.append("-")
        if loss is not None:
            args += [str(int(loss[0])), str(max(0, math.ceil(loss[1] / d.spec.sample_time - 1e-9)))]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=3600)
    if proc.returncode != 0:
        raise RuntimeError(f"the validation simulation failed ({proc.returncode}): {proc.stderr}")
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    text = csv_path.read_text()
    csv_path.unlink()
    trace = read_csv(text, d.spec.n, d.h if d.is_task else None)
    sim = d.spec.simulation
    first_event = loss[1] if loss is not None else (sim.events[0].at if sim.events else None)
    band = d.spec.acceptance.steady_state_error_max
    m = metrics.compute(trace.t, trace.e, [ax.name for ax in d.spec.axes], sim.reference.type == "constant",
                        first_event, summary["max_abs_tau"], band=band)
    return SimResult(trace, summary, m, text)


def simulate(d: Design, cc: str | None = None) -> SimResult:
    """Generate, compile and run the validation simulation of design `d`."""
    with tempfile.TemporaryDirectory(prefix="syncgen-sim-") as tmp:
        exe = compile_sim(d, Path(tmp), cc=cc)
        return run_sim(d, exe)
