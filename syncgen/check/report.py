"""`syncgen report`: one self-contained HTML page of a spec's design and its verification.

The page holds the spec (its text and its key facts), every check of one `verify` run (failing
ones first; the page renders the very `Report` object that `verify --json` would print, so the two
cannot disagree), the validation simulation's plots (PNG, inline as data: URIs), the robustness
sweep's checks when one was run, the loop margins (that run's `margins.*` checks, and the Bode and
Nyquist plots of every loop broken at the plant input, from `margins(design)` drawn by
`write_margin_plots`, inline too) and the generated C API (`report_header` reads it back from
`<name>.h`).

The page needs nothing but a browser: no network, no external file, no JavaScript; its Content
Security Policy forbids scripts and every source but inline images and styles. Every piece of
text from the spec reaches it through Jinja2 autoescaping (the spec text, its description and
comments may hold markup). It is written whole or not at all (temporary file and rename).
"""

from __future__ import annotations

import base64
import hashlib
import io
import json
import math
import os
import struct
import tempfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ..errors import EnvironmentProblem
from ..emit import codegen
from ..spec.model import Spec
from ..synthesis.law import design
from ..toolchain.cc import CompileError, find_cc
from ..version import __version__
from .marginplots import MS_LIMIT, write_margin_plots
from .margins import LoopMargins, judged, margins
from .report_header import parse_header
from .simulate import simulate, write_file
from .verify import Report, verify

REPORT_DPI = 90              # plots: 900 px wide (10 in figures), readable and small (~70 kB each)
TEMPLATE = "report.html.j2"
MAX_SPEC_TEXT = 1_000_000    # characters of the spec shown (the loader's limit is of the same order)


@dataclass(frozen=True)
class Page:
    html: str
    report: Report           # the verify run the page shows


def _cannot(path: Path, why: str) -> EnvironmentProblem:
    return EnvironmentProblem(f"cannot write the report (-o) to {path}: {why}")


def check_output(path: str | Path) -> None:
    """Before any work: raise EnvironmentProblem (exit 3) if the report cannot be written to `path`
    (a folder there, a missing or read-only parent folder)."""
    path = Path(path)
    parent = path.absolute().parent
    if path.is_dir():
        raise _cannot(path, "it is a folder")
    if not parent.is_dir():
        raise _cannot(path, f"no such folder {parent}")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise _cannot(path, f"the folder {parent} is not writable")


def spec_text(spec: Spec) -> str:
    """The spec file's text as it was loaded (checked against the sha256 of the bytes the loader read)."""
    try:
        data = Path(spec.source).read_bytes()
    except OSError as exc:
        return f"(the spec file {spec.source} cannot be read again: {exc.strerror or exc})"
    if hashlib.sha256(data).hexdigest() != spec.sha256:
        return f"(the spec file {spec.source} changed after it was loaded; its text is not shown)"
    text = data.decode("utf-8", errors="replace").replace("\x00", "\ufffd")
    return text if len(text) <= MAX_SPEC_TEXT else text[:MAX_SPEC_TEXT] + "\n... (cut)"


def figure_text(value) -> str:
    """A check's figure as the page shows it (6 significant digits; `verify --json` has the exact value)."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return "none" if value is None else str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return "inf" if value > 0 else "-inf" if value < 0 else "nan"
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def _check_rows(report: Report) -> list[dict]:
    """Every check, the failing ones first (each group in verify's order)."""
    ordered = [c for c in report.checks if not c.passed] + [c for c in report.checks if c.passed]
    return [{"name": c.name, "figure": figure_text(c.value), "exact": json.dumps(c.value),
             "threshold": c.threshold, "passed": c.passed, "path": c.path, "detail": c.detail}
            for c in ordered]


def _axes(spec: Spec) -> list[dict]:
    return [{"name": ax.name, "motion": ax.motion, "inertia": f"{ax.inertia:g} {ax.inertia_unit}",
             "limit": f"{ax.torque_limit:g} {ax.effort_unit}" if ax.torque_limit is not None else "none",
             "units": f"{ax.position_unit}, {ax.velocity_unit}, {ax.effort_unit}"} for ax in spec.axes]


def _facts(spec: Spec) -> list[tuple[str, str]]:
    c = spec.coupling
    facts = [("name", spec.name), ("mode", c.mode.value), ("axes", str(spec.n)),
             ("sample time", f"{spec.sample_time:g} s ({1.0 / spec.sample_time:g} Hz)"), ("real", spec.real)]
    if c.matrix is not None:
        facts.append(("coupling matrix T", c.matrix_name or "explicit"))
    if c.alpha is not None:
        facts.append(("alpha", ", ".join(f"{a:g}" for a in c.alpha)))
    if c.lam is not None:
        facts.append(("lambda", f"{c.lam:g}" + (f" ({c.formulation})" if c.formulation else "")))
    facts.append(("control law", spec.control.law.type.value + (f" (sync loop: {spec.sync.law.type.value})"
                                                                 if spec.sync else "")))
    facts.append(("disturbance observer", "gain " + ", ".join(f"{g:g}" for g in spec.dob_gain) if spec.dob_gain else
                  "none: the sensors' observer estimates the disturbance" if spec.sensors is not None
                  and spec.sensors.estimator == "observer" else "none"))
    sn = spec.sensors
    facts.append(("sensors", "none: the controller is given q and dq" if sn is None else
                  f"encoder counts, {sn.estimator} estimator at " + ", ".join(sorted({f"{b:g}" for b in sn.bandwidth}))
                  + " rad/s; " + ", ".join(sorted({f"{c:.6g} counts/{ax.position_unit}"
                                                   for c, ax in zip(sn.counts_per_unit, spec.axes)})) + "; "
                  + "/".join(sorted({f"{b}" for b in sn.counter_bits})) + "-bit counters"))
    if spec.task is not None:
        coords = spec.task.coordinates or ()
        facts.append(("task coordinates", ", ".join(f"{t.name} [{t.unit}]" if t.unit else t.name for t in coords)
                      or f"{spec.n} (h1..h{spec.n})"))
    acc = spec.acceptance
    keys = ["settling_time_max", "steady_state_error_max", "sync_error_max", "peak_error_max", "recovery_time_max"]
    if any(ax.torque_limit is not None for ax in spec.axes):
        keys.append("saturation_max")
    if spec.sensors is not None:
        keys += ["torque_ripple_max", "velocity_error_max"]
    limits = [f"{k} {getattr(acc, k):g}" for k in keys if getattr(acc, k) is not None]
    facts.append(("acceptance", ", ".join(limits) or "none"))
    facts.append(("spec sha256", spec.sha256))
    return facts


def plot_images(spec: Spec, result, dpi: int = REPORT_DPI) -> list[dict]:
    """The simulation's figures as inline PNG data: URIs, with their pixel size."""
    from .plots import figures

    out = []
    for kind, fig in figures(spec, result).items():
        buf = io.BytesIO()
        fig.savefig(buf, dpi=dpi, format="png", metadata={"Software": None})
        width, height = (round(v) for v in fig.get_size_inches() * dpi)
        out.append({"kind": kind, "title": fig.get_suptitle() or kind, "width": width, "height": height,
                    "uri": "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")})
    return out


_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_MARGIN_KINDS = {"bode": "Bode plot of the loop transfer L: |L|, the phase of L, and |S| = |1/(1+L)|, "
                         f"|T| = |L/(1+L)| with the Ms = {MS_LIMIT:g} line",
                 "nyquist": f"Nyquist plot of L, with the critical point -1 and the Ms = {MS_LIMIT:g} circle around it"}
_PLANTS = {"nominal": "nominal inertia", "simulated_inertia": "the simulation's inertia (simulation.plant.inertia_scale)",
           "compliant": "the compliant plant (simulation.plant.load_inertia, stiffness, damping: two-mass drives)",
           "rigid_body": "the arm's rigid-body dynamics (simulation.plant.dynamics) linearized at the operating point"}


def png_display_size(png: bytes, dpi: int = REPORT_DPI) -> tuple[int, int]:
    """The CSS pixel size that shows a PNG at `dpi` (the simulation plots' scale): its pixel size scaled by
    dpi / the resolution its pHYs chunk records (matplotlib writes it); the pixel size without one."""
    if png[:8] != _PNG_SIGNATURE or png[12:16] != b"IHDR":
        raise ValueError("not a PNG")
    width, height = struct.unpack(">II", png[16:24])
    at = 8
    while at + 8 <= len(png):
        length, kind = struct.unpack(">I4s", png[at:at + 8])
        if kind == b"pHYs" and length == 9:
            x_per_m, _, unit = struct.unpack(">IIB", png[at + 8:at + 17])
            if unit == 1 and x_per_m > 0:         # pixels per metre
                scale = dpi / (x_per_m * 0.0254)
                return max(1, round(width * scale)), max(1, round(height * scale))
            break
        if kind in (b"IDAT", b"IEND"):            # pHYs comes before the image data
            break
        at += 12 + length
    return width, height


def margin_images(spec: Spec, loops: list[LoopMargins], dpi: int = REPORT_DPI) -> list[dict]:
    """The margins' Bode and Nyquist plots (write_margin_plots, into a temporary folder) as inline PNG data:
    URIs, per plant in margins()'s order, Bode first; each shown at the simulation plots' scale."""
    with tempfile.TemporaryDirectory(prefix="syncgen-report-") as tmp:
        data = {p.name: p.read_bytes() for p in write_margin_plots(spec.name, loops, Path(tmp), dpi=REPORT_DPI)}
    out = []
    for plant in dict.fromkeys(m.plant for m in loops):
        for kind, what in _MARGIN_KINDS.items():
            png = data[f"{spec.name}_{kind}_{plant}.png"]
            width, height = png_display_size(png, dpi)
            out.append({"kind": kind, "plant": plant, "width": width, "height": height,
                        "title": f"{what}; {_PLANTS.get(plant, plant.replace('_', ' '))}",
                        "uri": "data:image/png;base64," + base64.b64encode(png).decode("ascii")})
    return out


def _margin_facts(spec: Spec, report: Report) -> dict:
    """What the margins section says about its loops: their names (from the margins.<loop>.<plant> checks,
    in verify's order), the plants, the acceptance thresholds and whether the checks judge them."""
    loops = [c.name[len("margins."):].rsplit(".", 1) for c in report.checks
             if c.name.startswith("margins.") and c.name.count(".") >= 2]
    names = list(dict.fromkeys(loop for loop, _ in loops))
    acc, scale = spec.acceptance, spec.simulation.plant.inertia_scale
    laws = [f"control.law {spec.control.law.type.value}"] + ([f"sync.law {spec.sync.law.type.value}"] if spec.sync else [])
    return {"axes": ", ".join(n for n in names if not n.startswith("e_s[")),
            "sync": ", ".join(n for n in names if n.startswith("e_s[")),
            "sync_what": ("T J^-T tau", "the task force at the operating point in the coupling matrix's coordinates")
            if spec.task is not None else ("T tau", "the torque in the coupling matrix's coordinates"),
            "simulated": "simulated_inertia" in {plant for _, plant in loops},
            "compliant": "compliant" in {plant for _, plant in loops},
            "rigid_body": "rigid_body" in {plant for _, plant in loops},
            "scale": ", ".join(f"{ax.name} x{s:g}" for ax, s in zip(spec.axes, scale)),
            "thresholds": (f"Ms <= {acc.sensitivity_peak_max:g}, phase margin >= {acc.phase_margin_min:g} deg, "
                           f"gain margin >= {acc.gain_margin_min:g} dB (up and down), "
                           f"delay margin >= {acc.delay_margin_min:g} samples"),
            "judged": judged(spec), "laws": ", ".join(laws)}


def _environment():
    import jinja2

    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(resources.files("syncgen.templates"))),
                              undefined=jinja2.StrictUndefined, autoescape=True,
                              trim_blocks=True, lstrip_blocks=True)


def render(spec: Spec, text: str, report: Report, plots: list[dict] | None, header: str | None,
           sweep: int = 0, note: str = "", margin_plots: list[dict] | None = None, margin_note: str = "") -> str:
    """The page, from one verify `report`, the simulation's `plots` (None: none, `note` says why), the
    margins' Bode and Nyquist plots (`margin_images`; None: none, `margin_note` says why) and the
    generated header's text."""
    rows = _check_rows(report)
    failed = [r for r in rows if not r["passed"]]
    symbols = parse_header(header) if header else []
    first = len(plots or []) + 1          # the margin figures are numbered after the simulation's
    numbered = [{**p, "number": first + i} for i, p in enumerate(margin_plots or [])]
    return _environment().get_template(TEMPLATE).render(
        spec=spec, text=text, facts=_facts(spec), axes=_axes(spec), rows=rows, failed=len(failed),
        elapsed=f"{report.elapsed:.1f}", version=__version__, plots=plots, plot_note=note, sweep=sweep,
        robustness=[r for r in rows if r["name"].startswith("robustness.")],
        margins=[r for r in rows if r["name"].startswith("margins.")], margin_facts=_margin_facts(spec, report),
        margin_plots=numbered, margin_note=margin_note or "none were drawn",
        symbols=symbols, header_name=f"{spec.name}.h", description=spec.description)


def build(spec: Spec, sweep: int = 0, seed: int | None = None, cc: str | None = None, progress=None,
          dpi: int = REPORT_DPI) -> Page:
    """Verify `spec` (one run, the page's checks), simulate it for the plots, draw its loops' Bode and
    Nyquist plots and render the page. Raises EnvironmentProblem without a C compiler."""
    cc = cc or find_cc()
    report = verify(spec, sweep=sweep, cc=cc, seed=seed, progress=progress)
    d = design(spec)
    header = codegen.render(d)[f"{spec.name}.h"].decode("utf-8")
    plots, note = None, ""
    if all(c.passed for c in report.checks if c.name == "compile.strict_c99"):
        try:
            plots = plot_images(spec, simulate(d, cc=cc), dpi)
        except CompileError as exc:        # the simulation did not build: the page says so
            note = f"the validation simulation did not compile: {exc.output[:2000]}"
    else:
        note = "the generated C did not compile (see compile.strict_c99): no simulation"
    margin_plots = margin_images(spec, margins(d), dpi)       # the loops of verify's margins.* checks
    return Page(render(spec, spec_text(spec), report, plots, header, sweep=sweep, note=note,
                       margin_plots=margin_plots), report)


def write_report(spec: Spec, out: str | Path, sweep: int = 0, seed: int | None = None, cc: str | None = None,
                 progress=None, dpi: int = REPORT_DPI) -> tuple[Path, Report]:
    """`syncgen report SPEC -o OUT`: check that OUT can be written, build the page, write it whole
    or not at all. Returns the path and the Report the page shows."""
    check_output(out)
    page = build(spec, sweep=sweep, seed=seed, cc=cc, progress=progress, dpi=dpi)
    return write_file(Path(out), page.html.encode("utf-8"), "the report (-o) to"), page.report
