"""The controller as an FMU (syncgen/emit/fmu.py) in closed loop in FMPy, against the native library.

    .venv/bin/python benchmarks/fmu_closed_loop.py [--duration 1] [--step 1e-3] [--no-validate]

The paper's rig (a copy of specs/paper4_coupled_error.yaml at sample_time 2.857142857142857e-05,
35 kHz, written to a temporary folder) is built as an FMU and driven through FMPy's low-level
FMU2Slave by a double-integrator plant per axis (the spec's simulated inertias and loads), the
torque held over each communication step; the rig's spec reads encoder counts (its `sensors` section), so
the plant's positions reach the FMU as 32-bit counter values (`counts.<axis>`, the plant's position in
counts rounded). The same loop runs syncgen.load's ctypes controller (`step_counts`) stepped k = step /
Ts times per communication step on the same inputs. Printed: the controller
steps the FMU counted (its `steps` output) and those the loop asked for, how many communication
steps' torques differ from the native ones in any bit, the loop's final error, and the problems
fmpy.validation.validate_fmu reports for the FMU of every spec in specs/. Not a timed test.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import syncgen  # noqa: E402
from syncgen.emit import fmu as fmu_mod  # noqa: E402
from syncgen.emit import write  # noqa: E402
from syncgen.emit.codegen import render  # noqa: E402

RIG = ROOT / "specs" / "paper4_coupled_error.yaml"
TS_35K = "2.857142857142857e-05"


def build(spec_path: Path, out: Path):
    spec = syncgen.load_spec(spec_path)
    d = syncgen.design(spec)
    files = render(d)
    folder = write(files, out, spec.name)
    path = out / fmu_mod.fmu_name(spec.name)
    path.write_bytes(fmu_mod.package_fmu(d, files))
    return spec, folder, path


class Plant:
    """a q'' = tau - load per axis, exact under a torque held over h."""

    def __init__(self, spec):
        plant = spec.simulation.plant
        self.a = np.array([ax.inertia * s for ax, s in zip(spec.axes, plant.inertia_scale)])
        self.load = np.array(plant.load, dtype=float)
        self.q, self.v = np.zeros(spec.n), np.zeros(spec.n)

    def counts(self, spec) -> np.ndarray:
        """The encoders' 32-bit counter values of the plant's position (or None without sensors)."""
        if spec.sensors is None:
            return None
        with np.errstate(invalid="ignore"):
            c = np.floor(self.q * np.array(spec.sensors.counts_per_unit) + 0.5)
        return np.where(np.isfinite(c), c, 0).astype(np.int64) % (1 << 32)

    def hold(self, tau, h):
        with np.errstate(over="ignore", invalid="ignore"):       # an unstable loop runs to inf: shown
            acc = (np.asarray(tau, dtype=float) - self.load) / self.a
            self.q, self.v = self.q + h * self.v + 0.5 * h * h * acc, self.v + h * acc


def run_fmu(spec, path: Path, ref, h: float, n_comm: int):
    md = read_model_description(str(path))
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=spec.name, instanceName="rig")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    kinds = ("ref", "dref") if spec.sensors else ("q", "dq", "ref", "dref")
    ins = [vr[f"{k}.{ax.name}"] for k in kinds for ax in spec.axes]
    counts_vr = [vr[f"counts.{ax.name}"] for ax in spec.axes] if spec.sensors else []
    tau_vr = [vr[f"tau.{ax.name}"] for ax in spec.axes]
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    plant, out = Plant(spec), []
    start = time.perf_counter()
    for i in range(n_comm):
        if spec.sensors:
            s.setInteger(counts_vr, [int(c) - (1 << 32) if c >= 1 << 31 else int(c) for c in plant.counts(spec)])
            s.setReal(ins, list(ref) + [0.0] * spec.n)
        else:
            s.setReal(ins, list(plant.q) + list(plant.v) + list(ref) + [0.0] * spec.n)
        s.doStep(currentCommunicationPoint=i * h, communicationStepSize=h)   # time from the integer i
        tau = np.array(s.getReal(tau_vr))
        out.append((s.getInteger([vr["status"]])[0], tau))
        plant.hold(tau, h)
    wall = time.perf_counter() - start
    steps = s.getReal([vr["steps"]])[0]
    s.terminate()
    s.freeInstance()
    return out, steps, wall, plant


def run_native(spec, folder: Path, ref, h: float, n_comm: int, k: int):
    ctl = syncgen.load(folder)
    plant, out = Plant(spec), []
    for _ in range(n_comm):
        counts = plant.counts(spec)
        for _ in range(k):
            if counts is None:
                status, tau = ctl.step(plant.q, plant.v, ref, np.zeros(spec.n))
            else:
                status, tau = ctl.step_counts(counts, ref, np.zeros(spec.n))
        out.append((status, tau.astype(np.float64)))
        plant.hold(tau, h)
    return out


def rig_35k(tmp: Path):
    """The rig's spec copied with sample_time 1/35000 s, built (C and FMU) in tmp."""
    text = RIG.read_text().replace("sample_time: 28.5e-6", f"sample_time: {TS_35K}")
    assert TS_35K in text
    spec_path = tmp / "paper4_coupled_error_35k.yaml"
    spec_path.write_text(text)
    return build(spec_path, tmp)


def closed_loop(spec, folder: Path, path: Path, duration: float, h: float) -> dict:
    ts = spec.sample_time
    k, n_comm = round(h / ts), round(duration / h)
    ref = np.array(spec.simulation.reference.value, dtype=float)
    got, steps, wall, plant = run_fmu(spec, path, ref, h, n_comm)
    native = run_native(spec, folder, ref, h, n_comm, k)
    differ = sum(1 for (sa, ta), (sb, tb) in zip(got, native)
                 if sa != sb or not np.array_equal(ta.view(np.uint64), tb.view(np.uint64)))
    return {"h": h, "k": k, "n_comm": n_comm, "steps": steps, "wall": wall, "differ": differ,
            "statuses": sorted({s for s, _ in got}), "peak_tau": max(float(np.max(np.abs(t))) for _, t in got),
            "final_error": float(np.max(np.abs(plant.q - ref)))}


def headline(spec, folder: Path, path: Path, duration: float, h: float) -> bool:
    r = closed_loop(spec, folder, path, duration, h)
    ts = spec.sample_time
    print(f"rig at {1 / ts:.0f} Hz (Ts = {ts!r} s), communication step {h!r} s = {h / ts!r} Ts -> k = {r['k']}")
    print(f"  {r['n_comm']} communication steps over {r['n_comm'] * h:g} s in FMPy ({r['wall']:.2f} s wall)")
    print(f"  controller steps counted by the FMU: {r['steps']:.0f} (asked for {r['k'] * r['n_comm']})")
    print(f"  communication steps whose torques or status differ from the native library in any bit: "
          f"{r['differ']} of {r['n_comm']}")
    print(f"  statuses seen: {r['statuses']}; peak |tau| {r['peak_tau']:.4g} N m; "
          f"final max |q - ref| {r['final_error']:.3g} rad")
    return r["steps"] == r["k"] * r["n_comm"] and r["differ"] == 0


def hold_sweep(spec, folder: Path, path: Path, duration: float, ks=(1, 2, 4, 8, 16, 35)) -> bool:
    """The same loop with shorter communication steps: where holding the plant's output and the
    torque over k controller steps still leaves the loop stable."""
    print(f"closed loop over {duration:g} s against the communication step (inputs and torque held over it):")
    print(f"  {'k':>3s} {'step s':>10s} {'FMU steps':>9s} {'differ':>6s} {'statuses':>9s} {'peak |tau|':>10s}"
          f" {'final |e|':>10s}")
    ok = True
    for k in ks:
        r = closed_loop(spec, folder, path, duration, k * spec.sample_time)
        ok &= r["steps"] == k * r["n_comm"] and r["differ"] == 0
        print(f"  {k:3d} {r['h']:10.4g} {r['steps']:9.0f} {r['differ']:6d} {str(r['statuses']):>9s}"
              f" {r['peak_tau']:10.3g} {r['final_error']:10.3g}")
    return ok


def validation() -> bool:
    ok = True
    with tempfile.TemporaryDirectory(prefix="syncgen-fmu-validate-") as tmp:
        for spec_path in sorted((ROOT / "specs").glob("*.yaml")):
            out = Path(tmp) / spec_path.stem
            _, _, path = build(spec_path, out)
            problems = validate_fmu(str(path))
            ok &= not problems
            print(f"  validate_fmu {spec_path.name:36s} problems: {len(problems)}"
                  + "".join(f"\n    {p}" for p in problems))
    return ok


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=1.0, help="s of closed loop (default 1)")
    parser.add_argument("--step", type=float, default=1e-3, help="communication step, s (default 1e-3)")
    parser.add_argument("--no-sweep", action="store_true", help="skip the loop at shorter communication steps")
    parser.add_argument("--no-validate", action="store_true", help="skip validate_fmu over specs/")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="syncgen-fmu-bench-") as tmp:
        spec, folder, path = rig_35k(Path(tmp))
        ok = headline(spec, folder, path, args.duration, args.step)
        if not args.no_sweep:
            ok &= hold_sweep(spec, folder, path, args.duration)
    if not args.no_validate:
        print("model descriptions (fmpy.validation.validate_fmu), every example spec:")
        ok &= validation()
    print("all figures reached" if ok else "FIGURES NOT REACHED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
