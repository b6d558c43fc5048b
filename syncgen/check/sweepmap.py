"""The gain map as a PNG (`verify --plot DIR` writes DIR/<name>_gain_map.png): pass and fail of the
design points of sweepgain.gain_map over the two gains of `sweep.map`.

Both axes are factors on the spec's value of their gain, on a log scale, so the nominal design
(marked) sits at 1 x 1; where the spec gives a gain one value on every axis, the opposite axis is
that gain's value in its unit. Each cell shows its score (the worst figure / its acceptance limit).
Built with matplotlib's Figure on an Agg canvas, saved without the "Software" tag (byte-identical).
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..spec.model import Spec
from .simulate import check_outputs, write_file
from .sweepgain import GainMap

COLOURS = {"pass": "#4daf4a", "fail": "#e41a1c", "unstable": "#555555"}
_SAVE = {"dpi": 120, "format": "png", "metadata": {"Software": None}}


def _edges(values) -> np.ndarray:
    """Cell edges on a log axis: geometric midpoints, extended by half a step at both ends."""
    v = np.log(np.asarray(values))
    mid = (v[1:] + v[:-1]) / 2
    return np.exp(np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]]))


def _label(key: str, unit: str, values: tuple[float, ...]) -> str:
    uniform = len(set(values)) == 1
    what = f"{values[0]:g}{' ' + unit if unit else ''}" if uniform else \
        "per axis " + ", ".join(f"{v:g}" for v in values) + (f" {unit}" if unit else "")
    return f"{key}: factor on the nominal ({what})"


def _secondary(ax, which: str, key: str, unit: str, values: tuple[float, ...]) -> None:
    if len(set(values)) != 1:
        return
    g = values[0]
    sec = (ax.secondary_xaxis("top", functions=(lambda f: f * g, lambda v: v / g)) if which == "x" else
           ax.secondary_yaxis("right", functions=(lambda f: f * g, lambda v: v / g)))
    from matplotlib.ticker import FuncFormatter, LogLocator
    axis = sec.xaxis if which == "x" else sec.yaxis
    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))      # a few plain ticks, no overlap
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(FuncFormatter(lambda v, _: ""))
    (sec.set_xlabel if which == "x" else sec.set_ylabel)(f"{key} [{unit or '-'}]", fontsize=9)


def render(spec: Spec, m: GainMap) -> bytes:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch
    from matplotlib.ticker import FuncFormatter

    fig = Figure(figsize=(8.6, 6.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    s = np.asarray(m.scores)
    kind = np.where(s <= 1.0, 0, np.where(np.isfinite(s), 1, 2))
    cmap = ListedColormap([COLOURS["pass"], COLOURS["fail"], COLOURS["unstable"]])
    ax.pcolormesh(_edges(m.xs), _edges(m.ys), kind, cmap=cmap, vmin=-0.5, vmax=2.5, edgecolors="white",
                  linewidth=0.6)
    ax.set_xscale("log")
    ax.set_yscale("log")
    plain = FuncFormatter(lambda v, _: f"{v:g}")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(plain)
        axis.set_minor_formatter(FuncFormatter(lambda v, _: ""))
    if len(m.xs) <= 16:
        for j, fy in enumerate(m.ys):
            for i, fx in enumerate(m.xs):
                text = "inf" if not np.isfinite(s[j, i]) else f"{s[j, i]:.2g}"
                ax.text(fx, fy, text, ha="center", va="center", fontsize=7, color="white")
    ax.plot([1.0], [1.0], marker="*", markersize=18, color="gold", markeredgecolor="black", linestyle="none",
            label="nominal design (spec)")
    ax.set_xlabel(_label(m.x, m.units[0], m.nominal[0]))
    ax.set_ylabel(_label(m.y, m.units[1], m.nominal[1]))
    _secondary(ax, "x", m.x, m.units[0], m.nominal[0])
    _secondary(ax, "y", m.y, m.units[1], m.nominal[1])
    n_pass = int((kind == 0).sum())
    ax.set_title(f"{spec.name}: acceptance at the spec's plant over {m.x} and {m.y}\n"
                 f"{n_pass} of {kind.size} design points pass; cell text: worst figure / its limit", fontsize=10)
    handles = [Patch(color=COLOURS["pass"], label="pass (score <= 1)"),
               Patch(color=COLOURS["fail"], label="fail (score > 1)"),
               Patch(color=COLOURS["unstable"], label="no figure: never settles, not finite,\nor the design refuses the point")]
    handles += ax.get_legend_handles_labels()[0]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.12, 1.0), fontsize=8, borderaxespad=0.0)
    buf = io.BytesIO()
    fig.savefig(buf, **_SAVE)
    return buf.getvalue()


def write_map(spec: Spec, m: GainMap, plot_dir: Path) -> Path:
    """DIR/<name>_gain_map.png, written whole or not at all (the folder made if needed)."""
    plot_dir = Path(plot_dir)
    check_outputs(plot_dir=plot_dir)
    plot_dir.mkdir(parents=True, exist_ok=True)
    return write_file(plot_dir / f"{spec.name}_gain_map.png", render(spec, m), "the gain map (--plot) to")
