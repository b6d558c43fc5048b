"""PNG plots of a simulated run, like the paper's Figs 2-4: tracking errors, torques, sync error.

Only plotting here: every figure comes from the trace and the spec. Figures are built with
`matplotlib.figure.Figure` on an Agg canvas (no pyplot, no global state), and saved without
the "Software" tag, so repeated runs write byte-identical files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..spec.model import Spec
from .simulate import SimResult

STEADY_FRACTION = 0.6          # the zoomed error panel shows the last 60% of the run
_SAVE = {"dpi": 120, "format": "png", "metadata": {"Software": None}}


def _figure(rows: int = 1):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 3.6 * rows + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    return fig, [fig.add_subplot(rows, 1, i + 1) for i in range(rows)]


def _marks(spec: Spec) -> list[tuple[float, str, str]]:
    """(time, label, colour) of every event and of the step disturbance."""
    sim = spec.simulation
    marks = [(ev.at, f"axis {ev.axis} ({spec.axes[ev.axis].name}) {ev.tracking}", "tab:red")
             for ev in sim.events]
    if sim.plant.step_disturbance is not None:
        marks.append((sim.plant.step_disturbance.at, "step disturbance", "tab:gray"))
    return marks


def _mark(ax, spec: Spec) -> None:
    lo, hi = ax.get_xlim()
    for at, label, colour in _marks(spec):
        if lo <= at <= hi:
            ax.axvline(at, color=colour, linestyle=":", linewidth=1.2)
            ax.text(at, 0.98, f" {label}", transform=ax.get_xaxis_transform(), rotation=90,
                    va="top", ha="right", fontsize=8, color=colour)


def _linthresh(e: np.ndarray) -> float:
    """The decade below most nonzero |e|: the symlog panel is linear only around the noise floor."""
    nonzero = np.abs(e[e != 0])
    return 10.0 ** np.floor(np.log10(np.percentile(nonzero, 10))) if nonzero.size else 1e-12


def _finish(fig, ax_list, spec: Spec, what: str, path: Path) -> Path:
    fig.suptitle(f"{spec.name} ({spec.coupling.mode.value}): {what}")
    for ax in ax_list:
        ax.grid(True, which="major", alpha=0.3)
        _mark(ax, spec)
    ax_list[-1].set_xlabel("time [s]")
    fig.savefig(path, **_SAVE)
    return path


def _labels(spec: Spec) -> list[str]:
    """Curve names: the axes, or the task coordinates h[k] in the task modes."""
    return [f"h[{k}]" for k in range(spec.n)] if spec.task is not None else [ax.name for ax in spec.axes]


def _errors(spec: Spec, result: SimResult, path: Path) -> Path:
    t, e = result.trace.t, result.trace.e
    fig, (full, zoom) = _figure(2)
    tail = t >= t[0] + (1 - STEADY_FRACTION) * (t[-1] - t[0])
    for k, label in enumerate(_labels(spec)):
        full.plot(t, e[:, k], linewidth=1.2, label=label)
        zoom.plot(t[tail], e[tail, k], linewidth=1.0, label=label)
    full.set_ylabel("e = h(q) - h_ref [task units]" if spec.task is not None else "e = q - ref [rad]")
    full.legend(loc="lower right", ncols=min(len(spec.axes), 6), fontsize=9)
    zoom.set_xlim(t[tail][0], t[-1])
    zoom.set_yscale("symlog", linthresh=_linthresh(e[tail]))   # linear near 0, log beyond
    zoom.set_ylabel(f"e [{'task units' if spec.task is not None else 'rad'}], last {STEADY_FRACTION:.0%} (symlog)")
    band = spec.acceptance.steady_state_error_max
    if band is not None:
        for sign in (1, -1):
            zoom.axhline(sign * band, color="k", linestyle="--", linewidth=0.8)
    return _finish(fig, [full, zoom], spec, "task errors" if spec.task is not None else "motion tracking errors",
                   path)


def _torques(spec: Spec, result: SimResult, path: Path) -> Path:
    t, tau = result.trace.t, result.trace.tau
    fig, (ax,) = _figure()
    for k, axis in enumerate(spec.axes):
        (line,) = ax.plot(t, tau[:, k], linewidth=1.0, label=axis.name)
        if axis.torque_limit is not None:
            for sign in (1, -1):
                ax.axhline(sign * axis.torque_limit, color=line.get_color(), linestyle="--", linewidth=0.9)
    ax.set_ylabel("tau [N m]")
    ax.legend(loc="upper right", ncols=min(len(spec.axes), 6), fontsize=9)
    return _finish(fig, [ax], spec, "control torques (dashed: limits)", path)


def _sync(spec: Spec, result: SimResult, path: Path) -> Path:
    t, e = result.trace.t, result.trace.e
    sync = e.max(axis=1) - e.min(axis=1)
    fig, (ax,) = _figure()
    if np.any(sync > 0):        # log scale; exact zeros (below the trace's resolution) left out
        ax.set_yscale("log")
        sync = np.where(sync > 0, sync, np.nan)
    ax.plot(t, sync, color="tab:purple", linewidth=1.0, label="max_k e_k - min_k e_k")
    limit = spec.acceptance.sync_error_max
    if limit is not None:
        ax.axhline(limit, color="k", linestyle="--", linewidth=0.8, label="acceptance limit")
    ax.set_ylabel(f"sync error [{'task units' if spec.task is not None else 'rad'}]")
    ax.legend(loc="upper right", fontsize=9)
    return _finish(fig, [ax], spec, "synchronization error", path)


def _positions(spec: Spec, result: SimResult, path: Path) -> Path:
    tr = result.trace
    fig, (ax,) = _figure()
    task = spec.task is not None
    values = tr.e + tr.ref if task else tr.q          # h(q) in the task modes
    for k, label in enumerate(_labels(spec)):
        (line,) = ax.plot(tr.t, values[:, k], linewidth=1.2, label=label)
        ax.plot(tr.t, tr.ref[:, k], color=line.get_color(), linestyle="--", linewidth=0.9)
    ax.set_ylabel("task coordinate h(q) [task units]" if task else "position [rad]")
    ax.legend(loc="lower right", ncols=min(len(spec.axes), 6), fontsize=9,
              title="h(q) (dashed: h_ref)" if task else "q (dashed: ref)")
    return _finish(fig, [ax], spec, "task coordinates and references" if task else "positions q and references",
                   path)


def plot_all(spec: Spec, result: SimResult, out_dir: str | Path) -> list[Path]:
    """Write <name>_{errors,torques,sync,positions}.png into out_dir; return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [plot(spec, result, out / f"{spec.name}_{what}.png")
            for what, plot in (("errors", _errors), ("torques", _torques),
                               ("sync", _sync), ("positions", _positions))]
