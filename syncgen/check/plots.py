"""PNG plots of a simulated run, like the paper's Figs 2-4: tracking errors, torques, sync error.

Only plotting here: every figure comes from the trace, its metrics and the spec, labelled in each
coordinate's own unit (rad or m, N m or N, a task coordinate's unit). Figures are built with
`matplotlib.figure.Figure` on an Agg canvas (no pyplot, no global state), and saved without
the "Software" tag, so repeated runs write byte-identical files. Legends sit right of the axes and
event labels in a band above them, so neither covers a trace; every labelled artist is in a legend.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..errors import EnvironmentProblem
from ..spec.model import Spec
from . import supervision
from .metrics import Metrics
from .simulate import SimResult, check_outputs, write_file

STEADY_FRACTION = 0.6          # the zoomed error panel shows the last 60% of the run
ZOOM_MARGIN = 1.5              # the zoom's limits: this factor beyond every value the table reports
LABEL_STAGGER = 0.12           # event labels nearer than this fraction of the time axis go on separate rows
_SAVE = {"dpi": 120, "format": "png", "metadata": {"Software": None}}
MANY = 10                      # more curves of one kind than this: colours along a map, the first and last named
_LEGEND = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0, "fontsize": 9}


def _figure(rows: int = 1, lines: int = 0):
    """A figure of `rows` panels; for more than MANY `lines` a line a curve (one per axis, say), their colours run
    along a sequential colour map in their order instead of repeating the ten of the default cycle."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.6 * rows + 0.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(rows, 1, i + 1) for i in range(rows)]
    if lines > MANY:
        for ax in axes:
            ax.set_prop_cycle(color=list(matplotlib.colormaps["viridis"](np.linspace(0.0, 0.9, lines))))
    return fig, axes


def _label(label: str, k: int, count: int) -> str:
    """The legend label of curve k of `count`: beyond MANY curves only the first and the last are named
    (`_more` adds what stands for the others); matplotlib leaves out labels starting with '_'."""
    return label if count <= MANY or k in (0, count - 1) else "_" + label


def _more(ax, count: int, what: str) -> None:
    """The legend entry for the curves `_label` left unnamed."""
    if count > MANY:
        ax.plot([], [], linestyle="none", label=f"... {count - 2} more {what} between them (colour: their order)")


def _marks(spec: Spec) -> list[tuple[float, str, str]]:
    """(time, label, colour) of every event and of the step disturbance, in time order."""
    sim = spec.simulation
    marks = [(ev.at, f"axis {ev.axis} ({spec.axes[ev.axis].name}) "
              + (ev.tracking if ev.tracking is not None else ev.fault.replace("_", " ")), "tab:red")
             for ev in sim.events]
    if sim.plant.step_disturbance is not None:
        marks.append((sim.plant.step_disturbance.at, "step disturbance", "tab:gray"))
    return sorted(marks)


def _mark(ax, spec: Spec) -> None:
    """Dotted lines at the events, their labels in the band above the axes (outside the traces)."""
    lo, hi = ax.get_xlim()
    last_at, row = -np.inf, 0
    for at, label, colour in _marks(spec):
        if not lo <= at <= hi:
            continue
        ax.axvline(at, color=colour, linestyle=":", linewidth=1.2)
        row = row + 1 if at - last_at < LABEL_STAGGER * (hi - lo) else 0
        last_at = at
        text = ax.text(at, 1.0, label, transform=ax.get_xaxis_transform(), va="bottom", ha="center",
                       fontsize=8, color=colour, clip_on=False)
        text.set_gid("event-label")
        text.set_y(1.0 + 0.012 + 0.075 * row)


def _with_unit(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


def _common_unit(units) -> str:
    units = set(units)
    return units.pop() if len(units) == 1 else ""


def _finish(fig, ax_list, spec: Spec, what: str):
    fig.suptitle(f"{spec.name} ({spec.coupling.mode.value}): {what}")
    for ax in ax_list:
        ax.grid(True, which="major", alpha=0.3)
        _mark(ax, spec)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(**_LEGEND)
    ax_list[-1].set_xlabel("time [s]")
    return fig


def _errors_label(m: Metrics) -> str:
    what = "e = h(q) - h_ref" if m.task else "e = q - ref"
    unit = _common_unit(a.unit for a in m.axes)
    return f"{what} [{unit}]" if unit else f"{what} (units in the legend)"


def _unit_suffix(m: Metrics) -> str:
    unit = _common_unit(a.unit for a in m.axes)
    return f" [{unit}]" if unit else ""


def zoom_limits(values: np.ndarray, reported) -> tuple[float, float]:
    """Symmetric limits of the zoomed error panel: beyond every plotted value and every figure the
    table reports (steady-state and peak errors, the acceptance band)."""
    top = max([float(np.nanmax(np.abs(values))) if values.size and np.any(np.isfinite(values)) else 0.0]
              + [abs(v) for v in reported if v is not None and np.isfinite(v)])
    top = top * ZOOM_MARGIN if top > 0 else 1e-12
    return -top, top


def _errors(spec: Spec, result: SimResult):
    t, e, m = result.trace.t, result.trace.e, result.metrics
    n = len(m.axes)
    fig, (full, zoom) = _figure(2, n)
    tail = t >= t[0] + (1 - STEADY_FRACTION) * (t[-1] - t[0])
    for k, a in enumerate(m.axes):
        label = _label(_with_unit(a.coordinate or a.name, a.unit), k, n)
        full.plot(t, e[:, k], linewidth=1.2, label=label)
        zoom.plot(t[tail], e[tail, k], linewidth=1.0, label=label)
    for ax in (full, zoom):
        _more(ax, n, "axes")
    full.set_ylabel(_errors_label(m))
    zoom.set_xlim(t[tail][0], t[-1])
    zoom.set_yscale("symlog", linthresh=_linthresh(e[tail]))   # linear near 0, log beyond
    band = spec.acceptance.steady_state_error_max
    reported = [a.steady_state_error for a in m.axes] + [a.peak_error for a in m.axes] + [band]
    peaks = [(k, a.peak_error) for k, a in enumerate(m.axes) if a.peak_error is not None]
    if peaks:        # the largest error after the first event, where the table's peak_error comes from
        k, peak = max(peaks, key=lambda p: p[1])
        i = int(np.nanargmax(np.where(t >= _first_event(spec), np.abs(e[:, k]), -np.inf)))
        if tail[i]:
            zoom.plot([t[i]], [e[i, k]], marker="v" if e[i, k] < 0 else "^", color="k", linestyle="none",
                      markersize=6, label=f"peak error {peak:.3g}{' ' + m.axes[k].unit if m.axes[k].unit else ''}")
    if band is not None:
        unit = _common_unit(a.unit for a in m.axes)
        zoom.axhline(band, color="k", linestyle="--", linewidth=0.8,
                     label=f"acceptance band ±{band:g}{' ' + unit if unit else ''}")
        zoom.axhline(-band, color="k", linestyle="--", linewidth=0.8)
    zoom.set_ylim(*zoom_limits(e[tail], reported))
    zoom.set_ylabel(f"{_errors_label(m).split(' = ')[0]}{_unit_suffix(m)}, last {STEADY_FRACTION:.0%} (symlog)")
    return _finish(fig, [full, zoom], spec, "task errors" if m.task else "motion tracking errors")


def _first_event(spec: Spec) -> float:
    sim = spec.simulation
    return sim.events[0].at if sim.events else -np.inf


def _linthresh(e: np.ndarray) -> float:
    """The decade below most nonzero |e|: the symlog panel is linear only around the noise floor."""
    nonzero = np.abs(e[(e != 0) & np.isfinite(e)])
    return 10.0 ** np.floor(np.log10(np.percentile(nonzero, 10))) if nonzero.size else 1e-12


def _torques(spec: Spec, result: SimResult):
    t, tau = result.trace.t, result.trace.tau
    fig, (ax,) = _figure(1, spec.n)
    for k, axis in enumerate(spec.axes):
        (line,) = ax.plot(t, tau[:, k], linewidth=1.0, label=_label(_with_unit(axis.name, axis.effort_unit), k, spec.n))
        if axis.torque_limit is not None:
            ax.axhline(axis.torque_limit, color=line.get_color(), linestyle="--", linewidth=0.9,
                       label=_label(f"{axis.name} limit ±{axis.torque_limit:g} {axis.effort_unit}", k, spec.n))
            ax.axhline(-axis.torque_limit, color=line.get_color(), linestyle="--", linewidth=0.9)
    _more(ax, spec.n, "axes")
    unit = _common_unit(ax_.effort_unit for ax_ in spec.axes)
    name = {"N m": "torque tau", "N": "force F"}.get(unit, "effort tau (torque or force)")
    ax.set_ylabel(f"{name} [{unit}]" if unit else f"{name} (units in the legend)")
    return _finish(fig, [ax], spec, "control efforts (dashed: limits)")


def _sync(spec: Spec, result: SimResult):
    t, m = result.trace.t, result.metrics
    sync = m.sync
    fig, (ax,) = _figure(1, len(sync.names))
    signals = sync.signals(result.trace.e)
    positive = signals[np.isfinite(signals) & (signals > 0)]
    if positive.size:          # log scale; exact zeros (below the trace's resolution) left out
        ax.set_yscale("log")
    for j, (name, unit) in enumerate(zip(sync.names, sync.units)):
        label = name if sync.rows is None else f"|{name}|"
        ax.plot(t, np.where(signals[:, j] > 0, signals[:, j], np.nan), linewidth=1.0,
                color="tab:purple" if sync.rows is None else None,
                label=_label(_with_unit(label, unit), j, len(sync.names)))
    _more(ax, len(sync.names), "components")
    limit = spec.acceptance.sync_error_max
    if not sync.names:
        ax.text(0.5, 0.5, f"no synchronization error: mode {spec.coupling.mode.value!r} synchronizes no coordinates"
                + ("\n(acceptance.sync_error_max does not apply)" if limit is not None else ""),
                transform=ax.transAxes, ha="center", va="center", fontsize=11,
                bbox={"facecolor": "white", "edgecolor": "0.7"}, zorder=5)
        ax.set_xlim(t[0], t[-1])
        ax.set_yticks([])
    elif limit is not None:
        ax.axhline(limit, color="k", linestyle="--", linewidth=0.8, label=f"acceptance limit {limit:g}{' ' + _common_unit(sync.units) if _common_unit(sync.units) else ''}")
    unit = _common_unit(sync.units)
    ax.set_ylabel(f"sync error [{unit}]" if unit else "sync error")
    return _finish(fig, [ax], spec, f"synchronization error ({sync.definition})" if sync.names
                   else "synchronization error")


def _positions(spec: Spec, result: SimResult):
    from matplotlib.lines import Line2D

    tr, m = result.trace, result.metrics
    compliant = [k for k in range(spec.n) if spec.simulation.plant.compliant(k)] if tr.q_load is not None else []
    n = len(m.axes)
    fig, axes = _figure(2 if compliant else 1, n)
    ax = axes[0]
    if compliant:      # the transmission's twist: invisible at the scale of the motion
        for j, k in enumerate(compliant):
            axes[1].plot(tr.t, tr.q[:, k] - tr.q_load[:, k], linewidth=1.0,
                         label=_label(_with_unit(f"{spec.axes[k].name} q - q_load", spec.axes[k].position_unit), j,
                                      len(compliant)))
        _more(axes[1], len(compliant), "drives")
        axes[1].set_ylabel("twist: the measured side less the load")
    values = tr.e + tr.ref if m.task else tr.q          # h(q) in the task modes
    for k, a in enumerate(m.axes):
        (line,) = ax.plot(tr.t, values[:, k], linewidth=1.2, label=_label(_with_unit(a.coordinate or a.name, a.unit),
                                                                           k, n))
        ax.plot(tr.t, tr.ref[:, k], color=line.get_color(), linestyle="--", linewidth=0.9)
    _more(ax, n, "axes")
    unit = _common_unit(a.unit for a in m.axes)
    what = "task coordinate h(q)" if m.task else "position q"
    ax.set_ylabel(f"{what} [{unit}]" if unit else f"{what} (units in the legend)")
    handles, labels = ax.get_legend_handles_labels()
    ref = Line2D([], [], color="0.4", linestyle="--", linewidth=0.9)
    fig = _finish(fig, axes, spec, "task coordinates and references" if m.task else "positions q and references")
    ax.legend(handles + [ref], labels + ["h_ref (dashed)" if m.task else "ref (dashed)"], **_LEGEND)
    return fig


def _velocity(spec: Spec, result: SimResult):
    """A sensors build: the true velocity and the controller's estimate from the counts, and the estimate's
    error (the figure noise.velocity_error judges over the last second)."""
    tr = result.trace
    n = spec.n
    fig, (ax, err) = _figure(2, n)
    for k, axis in enumerate(spec.axes):
        (line,) = ax.plot(tr.t, tr.dq[:, k], linewidth=1.2,
                          label=_label(_with_unit(f"{axis.name} true", axis.velocity_unit), k, n))
        ax.plot(tr.t, tr.dq_est[:, k], color=line.get_color(), linestyle="--", linewidth=0.9,
                label=_label(f"{axis.name} estimated", k, n))
        err.plot(tr.t, tr.dq_est[:, k] - tr.dq[:, k], color=line.get_color(), linewidth=0.8,
                 label=_label(_with_unit(f"{axis.name} estimate - true", axis.velocity_unit), k, n))
    for a in (ax, err):
        _more(a, n, "axes")
    unit = _common_unit(a.velocity_unit for a in spec.axes)
    ax.set_ylabel(f"velocity [{unit}]" if unit else "velocity (units in the legend)")
    err.set_ylabel(f"estimate error [{unit}]" if unit else "estimate error")
    return _finish(fig, [ax, err], spec, f"velocity estimated from the encoder counts ({spec.sensors.estimator}, "
                   f"recorded every {spec.simulation.record_interval:g} s)")


KINDS = (("errors", _errors), ("torques", _torques), ("sync", _sync), ("positions", _positions),
         ("velocity", _velocity))


def figures(spec: Spec, result: SimResult) -> dict:
    """The figures (matplotlib Figure objects), by kind: the velocity estimate's only for a sensors build;
    with a supervision section the supervisor's trip is marked on each."""
    out = {what: make(spec, result) for what, make in KINDS
           if what != "velocity" or result.trace.dq_est is not None}
    trip = supervision.figures(spec, result.summary)
    if trip is not None and trip.trip_time is not None:
        label = f"supervisor trip ({supervision.flag_names(trip.trip_flags)})"
        for fig in out.values():
            for ax in fig.axes:
                ax.axvline(trip.trip_time, color="tab:purple", linestyle="--", linewidth=1.2, label=None)
                text = ax.text(trip.trip_time, 0.97, label + " ", transform=ax.get_xaxis_transform(), va="top",
                               ha="right", fontsize=8, color="tab:purple")
                text.set_gid("trip-label")
    return out


def plot_all(spec: Spec, result: SimResult, out_dir: str | Path) -> list[Path]:
    """Write <name>_{errors,torques,sync,positions}.png into out_dir (created); return their paths.
    Raises EnvironmentProblem (exit 3) if it cannot be written; each file is written whole or not at all."""
    out = Path(out_dir)
    check_outputs(plot_dir=out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise EnvironmentProblem(f"cannot write the plots (--plot) into {out}: {exc.strerror or exc}") from None
    paths = []
    for what, fig in figures(spec, result).items():
        buf = io.BytesIO()
        fig.savefig(buf, **_SAVE)
        paths.append(write_file(out / f"{spec.name}_{what}.png", buf.getvalue(), "the plots (--plot) into"))
    return paths
