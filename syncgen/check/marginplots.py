"""PNG Bode (|L|, phase of L, |S| and |T|) and Nyquist plots of the classical margins (margins.py), per plant,
every loop broken at the plant input (torque, or a component of T tau), the others closed; a margin that does
not exist (inf) is left unmarked. Like plots.py: a `Figure` on an Agg canvas (matplotlib imported only when
drawing), saved without the "Software" tag (the same bytes each run), each file written whole or not at all."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from ..errors import EnvironmentProblem
from .margins import LoopMargins
from .simulate import write_file

MS_LIMIT = 2.0                  # the usual robustness threshold Ms <= 2 (6 dB; the circle of radius 1/2 at -1)
MANY_LOOPS = 8                  # above this many loops in a figure: thinner lines, a smaller two-column legend
BODE_DB_RANGE = 120.0           # |L| is drawn within +-this (dB), its phase below the top (above: rounding noise)
BODE_DECADES_BELOW = 100.0      # the frequency axis starts this factor below the lowest mark (or at the grid's start)
PHASE_FLOOR = 1e-12             # nor below this (rounding around a zero of L on the unit circle, such as z = -1)
NYQUIST_WINDOW = ((-3.0, 2.0), (-2.5, 2.5))     # real, imag limits around the critical point
NYQUIST_CLIP = 50.0             # |L| beyond this is not drawn (the integrators send L to infinity)
_SAVE = {"dpi": 150, "format": "png", "metadata": {"Software": None}}
_TWO_PI = 2.0 * math.pi
_MARKS = {"gain": {"marker": "o", "markersize": 5}, "phase": {"marker": "x", "markersize": 7, "markeredgewidth": 1.5},
          "peak": {"marker": "^", "markersize": 6}}      # the crossovers' and the Ms peaks' marks, and their keys


def _figure(rows: int, size: tuple[float, float]):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, list(fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0])


def _fmt(value: float | None) -> str:
    return "inf" if value is None or not math.isfinite(value) else f"{value:.1f}"


def _db(x) -> np.ndarray:
    return 20.0 * np.log10(np.maximum(np.abs(x), 1e-300))       # an exact zero far below the panels, not -inf


def _phase(m: LoopMargins) -> np.ndarray:
    """The unwrapped phase of L (deg), in (-360, 0] at the gain crossover (else at the lowest frequency); nan
    where |L| is at rounding level or above the magnitude panel (where the computed phase is rounding noise)."""
    gain = np.abs(m.response)
    valid = (gain > PHASE_FLOOR) & (gain < 10.0 ** (BODE_DB_RANGE / 20.0))
    phase = np.full(gain.shape, np.nan)
    if valid.any():
        phase[valid] = np.degrees(np.unwrap(np.angle(m.response[valid])))
        w_c = m.gain_crossover if m.gain_crossover is not None and math.isfinite(m.gain_crossover) else 0.0
        at = np.interp(w_c, m.omega[valid], phase[valid])      # below the grid: the lowest frequency's phase
        phase -= 360.0 * math.ceil(at / 360.0)
    return phase


def _phase_crossings(omega: np.ndarray, phase: np.ndarray) -> list[tuple[float, float]]:
    """(rad/s, deg) where the phase passes -180 (mod 360), log-interpolated; the Nyquist end too if it is there."""
    q = (phase + 180.0) / 360.0
    with np.errstate(invalid="ignore"):
        steps = np.nonzero((np.diff(np.floor(q)) != 0) & np.isfinite(q[:-1]) & np.isfinite(q[1:]))[0]
    out = []
    for i in steps:
        k = max(math.floor(q[i]), math.floor(q[i + 1]))
        t = (k - q[i]) / (q[i + 1] - q[i])
        out.append((float(np.exp(np.log(omega[i]) + t * np.log(omega[i + 1] / omega[i]))), 360.0 * k - 180.0))
    if math.isfinite(q[-1]) and abs(q[-1] - round(q[-1])) < 1e-6 and (not steps.size or steps[-1] != q.size - 2):
        out.append((float(omega[-1]), 360.0 * round(q[-1]) - 180.0))
    return out


def _styles(loops: list[LoopMargins]) -> tuple[list, float, dict]:
    """Each loop's colour, the line width and the legend's font settings (smaller when there are many)."""
    from matplotlib import colormaps

    many = len(loops) > MANY_LOOPS
    cmap = colormaps["tab10" if len(loops) <= 10 else "tab20"]
    legend = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0,
              "fontsize": 7 if many else 9, "ncols": 2 if many else 1}
    return [cmap(i % cmap.N) for i in range(len(loops))], 0.8 if many else 1.4, legend


def _title(spec_name: str, plant: str, loops: list[LoopMargins], what: str) -> str:
    sync = " (e_s[i]: broken at component i of T tau)" if any(m.name.startswith("e_s[") for m in loops) else ""
    return (f"{spec_name}, {plant.replace('_', ' ')} plant: {what}\n"
            f"loop broken at the plant input (torque){sync}, others closed")


def _bode_loop(axes, m: LoopMargins, colour, width: float) -> list[float]:
    """One loop's curves and marks in the three panels; return the frequencies (Hz) of its marks."""
    mag, ph, sens = axes
    f, L = m.omega / _TWO_PI, m.response
    mag.plot(f, _db(L), color=colour, linewidth=width,
             label=f"{m.name}: PM {_fmt(m.phase_margin)} deg, GM {_fmt(m.gain_margin)} dB")
    marks = [m.sensitivity_peak_at]
    if m.gain_crossover is not None and math.isfinite(m.gain_crossover):
        mag.plot(m.gain_crossover / _TWO_PI, 0.0, color=colour, **_MARKS["gain"])
        marks.append(m.gain_crossover)
    phase = _phase(m)
    ph.plot(f, phase, color=colour, linewidth=width)
    for w, p in _phase_crossings(m.omega, phase):
        ph.plot(w / _TWO_PI, p, color=colour, **_MARKS["phase"])
        marks.append(w)
    sens.plot(f, _db(1.0 / (1.0 + L)), color=colour, linewidth=width)
    sens.plot(f, _db(L / (1.0 + L)), color=colour, linewidth=width, linestyle="--")
    if math.isfinite(m.sensitivity_peak):
        sens.plot(m.sensitivity_peak_at / _TWO_PI, _db(m.sensitivity_peak), color=colour, **_MARKS["peak"])
    return [w / _TWO_PI for w in marks if math.isfinite(w) and w > 0]


def _bode_legends(axes, legend: dict) -> None:
    """The loops (with their margins) in the first panel's legend; in each panel, what its lines and marks mean."""
    from matplotlib.lines import Line2D

    def key(label: str, **style):
        return Line2D([], [], label=label, **{"color": "0.3", "linestyle": "none", **style})

    mag, ph, sens = axes
    one = {**legend, "ncols": 1}
    mag.legend(handles=mag.get_legend_handles_labels()[0] + [key("gain crossover (0 dB)", **_MARKS["gain"])], **legend)
    ph.legend(handles=[key("-180 deg (mod 360)", color="k", linestyle="-", linewidth=0.8),
                       key("phase crossover", **_MARKS["phase"])], **one)
    sens.legend(handles=[key("|S| = |1/(1+L)|", linestyle="-"), key("|T| = |L/(1+L)|", linestyle="--"),
                         key(f"Ms = {MS_LIMIT:g} ({_db(MS_LIMIT):.1f} dB)", color="k", linestyle="--", linewidth=0.9),
                         key("Ms peak", **_MARKS["peak"])], **one)


def _bode(spec_name: str, plant: str, loops: list[LoopMargins]):
    fig, axes = _figure(3, (10.0, 10.0))
    mag, ph, sens = axes
    colours, width, legend = _styles(loops)
    marks = [f for m, c in zip(loops, colours) for f in _bode_loop(axes, m, c, width)]
    mag.axhline(0.0, color="k", linewidth=0.8)
    lo, hi = ph.get_ylim()
    for k in range(math.ceil((lo + 180.0) / 360.0), math.floor((hi + 180.0) / 360.0) + 1):
        ph.axhline(360.0 * k - 180.0, color="k", linewidth=0.8)
    sens.axhline(_db(MS_LIMIT), color="k", linestyle="--", linewidth=0.9)
    mag.set_ylim(max(mag.get_ylim()[0], -BODE_DB_RANGE), min(mag.get_ylim()[1], BODE_DB_RANGE))
    sens.set_ylim(max(sens.get_ylim()[0], -BODE_DB_RANGE / 2), max(sens.get_ylim()[1], _db(MS_LIMIT) + 3.0))
    for f_n in sorted({1.0 / (2.0 * m.sample_time) for m in loops}):      # the Nyquist frequency 1/(2 Ts)
        for ax in axes:
            ax.axvline(f_n, color="0.3", linestyle=":", linewidth=1.0)
        mag.text(f_n, 1.0, f"Nyquist {f_n:.5g} Hz ", transform=mag.get_xaxis_transform(), ha="right", va="top",
                 rotation=90, fontsize=8, color="0.3")
    _bode_legends(axes, legend)
    for ax, label in zip(axes, ("|L| (dB)", "phase of L (deg)", "|S|, |T| (dB)")):
        ax.set(xscale="log", ylabel=label)
        ax.grid(True, which="major", alpha=0.3)
    start, nyquist = min(m.omega[0] for m in loops) / _TWO_PI, max(m.omega[-1] for m in loops) / _TWO_PI
    sens.set(xlim=(max(start, min(marks, default=start) / BODE_DECADES_BELOW), 1.1 * nyquist), xlabel="frequency (Hz)")
    fig.suptitle(_title(spec_name, plant, loops, "Bode plot of the loop transfer L"))
    return fig


def _nyquist(spec_name: str, plant: str, loops: list[LoopMargins]):
    from matplotlib.patches import Circle

    fig, (ax,) = _figure(1, (11.5, 7.0))
    colours, width, legend = _styles(loops)
    for m, c in zip(loops, colours):
        L = np.where(np.abs(m.response) <= NYQUIST_CLIP, m.response, np.nan)
        ax.plot(L.real, L.imag, color=c, linewidth=width, label=f"{m.name}: GM {_fmt(m.gain_margin)} dB "
                f"(lower {_fmt(m.lower_gain_margin)} dB), PM {_fmt(m.phase_margin)} deg")
        ax.plot(L.real, -L.imag, color=c, linewidth=width, linestyle=":")
    ax.add_patch(Circle((-1.0, 0.0), 1.0 / MS_LIMIT, fill=False, color="tab:red", linestyle="--", linewidth=1.0,
                        label=f"|1 + L| = 1/{MS_LIMIT:g} (Ms = {MS_LIMIT:g} circle)"))
    ax.add_patch(Circle((0.0, 0.0), 1.0, fill=False, color="0.6", linestyle=":", linewidth=0.9, label="|L| = 1"))
    ax.plot(-1.0, 0.0, "+", color="red", markersize=14, markeredgewidth=2.0, label="critical point -1")
    ax.plot([], [], color="0.3", linestyle=":", linewidth=width, label="negative frequencies (mirror)")
    ax.set(xlim=NYQUIST_WINDOW[0], ylim=NYQUIST_WINDOW[1], xlabel="Re L", ylabel="Im L")
    ax.set(aspect="equal", anchor="W")      # square, at the left of its room: the legend beside it, not cut off
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(**{**legend, "ncols": 1})
    fig.suptitle(_title(spec_name, plant, loops, f"Nyquist plot of L (|L| > {NYQUIST_CLIP:g} not drawn)"))
    return fig


def write_margin_plots(spec_name: str, loops: list[LoopMargins], out_dir: Path, dpi: int = 150) -> list[Path]:
    """Write <spec_name>_{bode,nyquist}_<plant>.png into out_dir (created) for each plant of the loops; return
    their paths, sorted. Raises EnvironmentProblem (exit 3) if a file cannot be written (whole or not at all)."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise EnvironmentProblem(f"cannot write the margin plots into {out}: {exc.strerror or exc}") from None
    paths = []
    for plant in dict.fromkeys(m.plant for m in loops):      # in the order margins() gives them
        group = [m for m in loops if m.plant == plant]
        for kind, make in (("bode", _bode), ("nyquist", _nyquist)):
            buf = io.BytesIO()
            make(spec_name, plant, group).savefig(buf, **{**_SAVE, "dpi": dpi})
            paths.append(write_file(out / f"{spec_name}_{kind}_{plant}.png", buf.getvalue(),
                                    "the margin plots into"))
    return sorted(paths)
