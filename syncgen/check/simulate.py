"""The compiled validation simulation: build it in a scratch folder, run it, read its trace."""

from __future__ import annotations

import json
import math
import os
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..synthesis.law import Design
from ..spec.model import Spec
from ..emit import codegen, simmetrics
from ..errors import EnvironmentProblem
from ..toolchain.cc import PORTABLE, STRICT, compile_c
from . import metrics, supervision


@dataclass(frozen=True)
class Trace:
    t: np.ndarray          # (m,)
    ref: np.ndarray        # (m, n)
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    status: np.ndarray     # (m,)
    e: np.ndarray          # (m, n): q - ref, or h(q) - h_ref in the task modes
    dq_est: np.ndarray | None = None   # (m, n): the controller's velocity estimate (a sensors build)
    q_load: np.ndarray | None = None   # (m, n): the load side's position (a spec with a compliant drive)


@dataclass(frozen=True)
class SimResult:
    trace: Trace
    summary: dict          # from the simulation itself, computed at every sample
    metrics: metrics.Metrics
    csv: str

    def as_dict(self, spec: Spec) -> dict:
        """`syncgen simulate --json`: the metrics, and the supervisor's figures with a supervision section."""
        fig = supervision.figures(spec, self.summary)
        return {**self.metrics.as_dict(), **({"supervision": fig.as_dict()} if fig is not None else {})}


def read_csv(text: str, n: int, h=None) -> Trace:
    """The simulation's CSV; `h` (a casadi Function q -> h(q)) makes the errors task errors."""
    lines = text.splitlines()
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    ref, q, dq, tau = (data[:, 1 + i * n:1 + (i + 1) * n] for i in range(4))
    dq_est = data[:, 1 + 4 * n:1 + 5 * n] if ",dq_est_" in lines[0] else None
    q_load = data[:, -1 - n:-1] if ",q_load_" in lines[0] else None      # the last columns before status
    task = q if h is None else np.array(h.map(q.shape[0])(q.T)).T
    return Trace(data[:, 0], ref, q, dq, tau, data[:, -1].astype(int), task - ref, dq_est, q_load)


def compile_sim(d: Design, workdir: Path, files: dict[str, bytes] | None = None, cc: str | None = None,
                opt: str = "-O3") -> Path:
    """Write the build into `workdir` and compile the simulation there (strict flags). -O3: about 15 % faster
    than -O2 on the examples, with the same results (no -ffast-math: the compiler may not reassociate, and
    -ffp-contract=off keeps multiply and add apart), which a sweep of 1000 runs feels."""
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
            tag: str = "", trace: bool = True) -> SimResult:
    """Run a compiled simulation. `plant` replaces the spec's plant (keys of plant_values);
    `loss` = (axis, time) replaces the spec's events by the loss of that axis's tracking controller.
    `trace` False (the spec's events, configuration-space modes: `traceless`): no CSV is written, and the
    metrics are the ones the simulation computed itself, equal to those of the trace (sim_metrics.c.j2)."""
    if not trace:
        if loss is not None or not traceless(d):
            raise ValueError("a run without a trace: the spec's events in a configuration-space mode only")
        return _run_traceless(d, exe, plant, tag)
    csv_path = exe.parent / f"{exe.name}{tag}.csv"
    args = [str(exe), str(csv_path)]
    if plant is not None or loss is not None:
        if plant is not None:
            args.append(str(_plant_file(d, exe, plant, tag)))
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
    window = event_window(d.spec, loss, float(trace.t[-1]))
    band = d.spec.acceptance.steady_state_error_max
    names, units = coordinates(d.spec)
    task = d.is_task
    m = metrics.compute(trace.t, trace.e, [ax.name for ax in d.spec.axes], sim.reference.type == "constant",
                        window.start if window else None, summary["max_abs_tau"], band=band, units=units,
                        sync=metrics.task_sync(d.T, names, units) if task else None,
                        coordinates=names if task else None, effort_units=[ax.effort_unit for ax in d.spec.axes],
                        window_end=window.end if window else None, ended_by=window.until if window else None)
    return SimResult(trace, summary, m, text)


def traceless(d: Design) -> bool:
    """Whether the simulation computes its metrics itself (the configuration-space modes)."""
    return not d.is_task


def _plant_file(d: Design, exe: Path, plant: dict, tag: str) -> Path:
    plant_path = exe.parent / f"{exe.name}{tag}.plant"
    values = [v for key in ("inertia", "viscous", "coulomb", "load", "step_torque", "spring") for v in plant[key]]
    plant_path.write_text(" ".join(repr(float(v)) for v in values) + "\n")
    return plant_path


def _run_traceless(d: Design, exe: Path, plant: dict | None, tag: str) -> SimResult:
    args = [str(exe), "--no-trace"] + ([str(_plant_file(d, exe, plant, tag))] if plant is not None else [])
    proc = subprocess.run(args, capture_output=True, text=True, timeout=3600)
    if proc.returncode != 0:
        raise RuntimeError(f"the validation simulation failed ({proc.returncode}): {proc.stderr}")
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    names, units = coordinates(d.spec)
    window = event_window(d.spec, None, simmetrics.last_time(d.spec))
    m = metrics.from_simulation(summary["metrics"], names, summary["max_abs_tau"], window, units=units,
                                effort_units=[ax.effort_unit for ax in d.spec.axes])
    return SimResult(None, summary, m, "")


def event_window(spec: Spec, loss: tuple[int, float] | None = None, end: float | None = None):
    """The window of the run's first event (metrics.recovery_window; None: no event): the spec's
    events, or the one `loss` that replaces them, to the next event or the step disturbance after it."""
    sim = spec.simulation
    step = sim.plant.step_disturbance
    events = [loss[1]] if loss is not None else [ev.at for ev in sim.events if ev.tracking is not None]
    return metrics.recovery_window(events[0] if events else None, events[1:], step.at if step else None,
                                   sim.duration if end is None else end)


def coordinates(spec: Spec) -> tuple[list[str], list[str]]:
    """(names, units) of the errors: the axes in the configuration-space modes, the task coordinates
    (h1, h2 ... without a unit where the spec names none) in the task modes."""
    if spec.task is None:
        return [ax.name for ax in spec.axes], [ax.position_unit for ax in spec.axes]
    coords = spec.task.coordinates
    if coords:
        return [c.name for c in coords], [c.unit for c in coords]
    return [f"h{k + 1}" for k in range(spec.n)], [""] * spec.n


def simulate(d: Design, cc: str | None = None) -> SimResult:
    """Generate, compile and run the validation simulation of design `d`."""
    with tempfile.TemporaryDirectory(prefix="syncgen-sim-") as tmp:
        exe = compile_sim(d, Path(tmp), cc=cc)
        return run_sim(d, exe)


def _cannot(what: str, path: Path, why: str) -> EnvironmentProblem:
    return EnvironmentProblem(f"cannot write {what} {path}: {why}")


def _existing_ancestor(path: Path) -> Path:
    p = path.absolute().parent
    while not os.path.lexists(p) and p != p.parent:
        p = p.parent
    return p


def check_outputs(csv_path: Path | None = None, plot_dir: Path | None = None) -> None:
    """Before a run: raise EnvironmentProblem (exit 3) if the trace file or the plot folder cannot be
    written (a missing or read-only folder, a file where a folder must be, a folder where the file)."""
    if csv_path is not None and plot_dir is not None and Path(csv_path).absolute().parent == Path(plot_dir).absolute():
        if Path(csv_path).is_dir():
            raise _cannot("the trace (--csv) to", Path(csv_path), "it is a folder")
        csv_path = None              # into the plot folder, which is checked (and made) below
    if csv_path is not None:
        csv_path, parent = Path(csv_path), Path(csv_path).absolute().parent
        if csv_path.is_dir():
            raise _cannot("the trace (--csv) to", csv_path, "it is a folder")
        if os.path.lexists(csv_path) and not csv_path.is_symlink() and not csv_path.is_file():
            raise _cannot("the trace (--csv) to", csv_path, "it exists and is not a regular file (a device or FIFO "
                          "is never replaced)")
        if csv_path.is_symlink():
            raise _cannot("the trace (--csv) to", csv_path, "it is a symbolic link (the trace replaces a file "
                          "whole and does not follow links)")
        if not parent.is_dir():
            above = _existing_ancestor(csv_path)
            raise _cannot("the trace (--csv) to", csv_path, f"{above} is not a folder" if os.path.lexists(above)
                          and not above.is_dir() else f"no such folder {parent}")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise _cannot("the trace (--csv) to", csv_path, f"the folder {parent} is not writable")
    if plot_dir is not None:
        plot_dir = Path(plot_dir)
        if os.path.lexists(plot_dir) and not plot_dir.is_dir():
            raise _cannot("the plots (--plot) into", plot_dir, "it exists and is not a folder")
        where = plot_dir if plot_dir.is_dir() else _existing_ancestor(plot_dir / "x")
        if not where.is_dir():
            raise _cannot("the plots (--plot) into", plot_dir, f"{where} is not a folder")
        if not os.access(where, os.W_OK | os.X_OK):
            raise _cannot("the plots (--plot) into", plot_dir, f"the folder {where} is not writable")


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_file(path: Path, data: bytes, what: str = "") -> Path:
    """Write `data` to `path` whole or not at all (a temporary sibling renamed over it); an OSError
    becomes EnvironmentProblem (exit 3) and leaves nothing behind."""
    path = Path(path)
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.absolute().parent)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as exc:
        if tmp is not None and os.path.lexists(tmp):
            os.unlink(tmp)
        raise _cannot(what or "the file", path, exc.strerror or str(exc)) from None
    return path


def write_csv(result: SimResult, path: Path) -> Path:
    """`syncgen simulate --csv`: the trace, written whole or not at all."""
    check_outputs(csv_path=path)
    return write_file(Path(path), result.csv.encode(), "the trace (--csv) to")


def _fmt(value, spec: str, unit: str = "") -> str:
    return "-" if value is None else format(value, spec) + (f" {unit}" if unit else "")


def report_text(spec: Spec, result: SimResult) -> str:
    """`syncgen simulate`'s table: the errors per axis (or task coordinate) and the efforts per axis,
    each in its unit, the supervisor's trip, and the sync error as the mode defines it."""
    m = result.metrics
    lines = [f"{spec.name}: {spec.coupling.mode.value}, {spec.n} axes, {spec.simulation.duration:g} s simulated"]
    what = "coordinate" if m.task else "axis"

    def recovery(a) -> str:       # none: an event, but not back within the band before its window ends
        return _fmt(a.recovery_time, '.4f') if a.recovery_time is not None or m.window is None else "none"
    lines.append(f"{what:<12}{'settling [s]':>14}{'steady err':>16}{'peak err':>16}{'recovery [s]':>14}"
                 + ("" if m.task else f"{'max |effort|':>16}"))
    for k, a in enumerate(m.axes):
        row = (f"{a.coordinate or a.name:<12}{_fmt(a.settling_time, '.4f'):>14}"
               f"{_fmt(a.steady_state_error, '.3e', a.unit):>16}{_fmt(a.peak_error, '.3e', a.unit):>16}"
               f"{recovery(a):>14}")
        if not m.task:
            row += f"{_fmt(m.max_abs_tau[k], '.4g', spec.axes[k].effort_unit):>16}"
        lines.append(row)
    if m.window is not None:
        lines.append(f"peak err and recovery: {m.window.text()}; recovery: the time after the event from "
                     "which |e| stays within the band (acceptance.steady_state_error_max, else 2% of |e(0)|) "
                     "up to then; none: not back within it before then")
    if m.task:
        lines.append(f"{'axis':<12}{'max |effort|':>16}")
        lines += [f"{ax.name:<12}{_fmt(v, '.4g', ax.effort_unit):>16}" for ax, v in zip(spec.axes, m.max_abs_tau)]
    if spec.sensors is not None:
        sm = result.summary
        lines.append(f"{'axis':<12}{'ripple p-p':>16}{'ripple RMS':>16}{'velocity err':>16}   (last second, "
                     f"encoder counts through the {spec.sensors.estimator} estimator)")
        lines += [f"{ax.name:<12}{_fmt(sm['tau_ripple_pp'][k], '.3e', ax.effort_unit):>16}"
                  f"{_fmt(sm['tau_ripple_rms'][k], '.3e', ax.effort_unit):>16}"
                  f"{_fmt(sm['velocity_error_rms'][k], '.3e', ax.velocity_unit):>16}" for k, ax in enumerate(spec.axes)]
    fig = supervision.figures(spec, result.summary)
    if fig is not None:
        lines += supervision.report_lines(spec, fig)
    sync = m.sync
    if m.sync_error is None:
        lines.append(f"sync error: none, mode {spec.coupling.mode.value!r} synchronizes no coordinates"
                     + (" (acceptance.sync_error_max does not apply)" if spec.acceptance.sync_error_max else ""))
    elif sync.rows is None:
        lines.append(f"sync error (last second, {sync.definition}): {_fmt(m.sync_error, '.3e', sync.units[0])}")
    else:
        lines.append(f"sync error (last second, largest |(T e_h)_j|): {_fmt(m.sync_error, '.3e')}")
        lines += [f"  {name:<28}{_fmt(v, '.3e', unit):>16}"
                  for name, unit, v in zip(sync.names, sync.units, m.sync_components)]
    return "\n".join(lines)
