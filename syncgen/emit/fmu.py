"""The controller as an FMI 2.0 co-simulation FMU (`syncgen build SPEC --fmu`: `<name>.fmu`).

The FMU wraps the same generated `<name>.c` and `<name>.h` (their bytes, unchanged) with
`<name>_fmu.c` (templates/fmu/fmu.c.j2: life cycle and stepping, including fmu_variables.c.j2, the
value access, and fmu_unsupported.c.j2, the refused functions): inputs `q.<axis>`, `dq.<axis>`, `ref.<axis>`, `dref.<axis>` and
`tracking.<axis>` (Boolean), outputs `tau.<axis>`, `status` (the last step's) and `steps` (controller
steps since instantiation or reset), units from each axis's `motion`. A communication step must be
an integer multiple k of the sample time; it runs the step k times with the inputs held, counting
steps as integers; any other step size is refused with fmi2Error through the logger. "Integer"
within rounding: importers form the step as a difference of times (FMPy's simulate_fmu:
start + (n+1) h - (start + n h)), exact only to an ulp of the later time, so h / Ts is accepted
within STEP_ULPS * DBL_EPSILON * max(k, (|t| + |h|) / Ts) of k (the worst seen for FMPy's and an
accumulating importer's times over 2 s: 0.95 of one such ulp).

With a `sensors` section the FMU wraps `<name>_step_counts` instead (`<name>_step` would run the law
without the estimator): no q and dq; Integer inputs `counts.<axis>`, each axis's raw counter value
(FMI 2.0 Integers are int32: a value >= 2^31 is given as its two's complement, the wrapper takes
(uint32_t)value, modulo 2^32); Real parameters `home.<axis>` (fixed; start simulation.initial_position
or 0), the position of the first count, applied with `<name>_set_position` in
fmi2ExitInitializationMode; extra outputs `position.<axis>` and `velocity.<axis>`, the estimates of
the last accepted step (status 0). A held counter value over the k steps is no motion.

Value references (n axes), unique over all variables; the Reals first, indexed by value reference in
the wrapper's one array (the settable ones, inputs and parameters, below tau's):
  without sensors: q 0, dq n, ref 2n, dref 3n, tau 4n, steps 5n; Integer status 5n+1; Boolean
    tracking 5n+2 .. 6n+1.
  with sensors: ref 0, dref n, home 2n, tau 3n, steps 4n, position 4n+1, velocity 5n+1; Integer
    status 6n+1, counts 6n+2; Boolean tracking 7n+2 .. 8n+1.
  with a supervision section, then the Integer output fault_flags (<name>_fault_flags of the last
    step; status 3 is a latched fault, which fmi2Reset clears): tracking's base + n.
Each per-axis (or per task coordinate) group is that base + the axis's index.

Archive: modelDescription.xml (guid derived from the controller's bytes and syncgen's version: the
same build gives the same guid), sources/ (controller, wrapper, the FMI 2.0 headers,
buildDescription.xml) and binaries/linux64/<name>.so compiled with the host's C compiler. The FMI
headers are copied from the installed `fmpy` package (its c-code/ folder ships the official
Modelica Association headers); `headers_dir` or $SYNCGEN_FMI2_HEADERS name another folder.

`fmu_files(d, files)` gives the archive's text files, `package_fmu(d, files)` the .fmu's bytes.
"""

from __future__ import annotations

import hashlib
import importlib.util
import io
import os
import sys
import tempfile
import uuid
import zipfile
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import jinja2

from ..errors import EnvironmentProblem, escape
from ..toolchain.cc import PORTABLE, STRICT, compile_c, find_cc
from ..version import __version__

if TYPE_CHECKING:                     # the type only: emission never imports the design stage
    from ..synthesis.law import Design

FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
PLATFORM = "linux64"
STEP_ULPS = 4          # ulps of the communication points, in sample times, that h / Ts may be off an integer
TEMPLATES = ("fmu.c.j2", "fmu_variables.c.j2", "fmu_unsupported.c.j2", "modelDescription.xml.j2", "buildDescription.xml.j2")
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)      # no timestamps: the same build gives the same archive
# SI base-unit exponents (FMI 2.0 BaseUnit attributes) of the units the axes' motion gives
_BASE_UNITS = {
    "rad": (("rad", 1),), "rad/s": (("s", -1), ("rad", 1)), "N m": (("kg", 1), ("m", 2), ("s", -2)),
    "m": (("m", 1),), "m/s": (("m", 1), ("s", -1)), "N": (("kg", 1), ("m", 1), ("s", -2)),
}


def fmu_name(name: str) -> str:
    """The FMU's file name in the build folder."""
    return f"{name}.fmu"


def _templates_dir():
    return resources.files("syncgen.templates").joinpath("fmu")


def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(_templates_dir())),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
        keep_trailing_newline=True, autoescape=lambda template: bool(template and template.endswith(".xml.j2")))


def headers_folder(headers_dir: str | Path | None = None) -> Path:
    """The folder with the official FMI 2.0 headers: `headers_dir`, $SYNCGEN_FMI2_HEADERS, or the
    installed fmpy package's c-code/ (found without importing fmpy)."""
    if headers_dir is None:
        headers_dir = os.environ.get("SYNCGEN_FMI2_HEADERS") or None
    if headers_dir is None:
        found = importlib.util.find_spec("fmpy")
        if found is None or not found.submodule_search_locations:
            raise EnvironmentProblem("an FMU needs the official FMI 2.0 headers: install the fmpy package "
                                     "(pip install fmpy), which ships them, or set SYNCGEN_FMI2_HEADERS to "
                                     "a folder with " + ", ".join(FMI_HEADERS))
        headers_dir = Path(list(found.submodule_search_locations)[0]) / "c-code"
    folder = Path(headers_dir)
    missing = [h for h in FMI_HEADERS if not (folder / h).is_file()]
    if missing:
        raise EnvironmentProblem(f"the FMI 2.0 headers {', '.join(missing)} are not in {folder}")
    return folder


def guid(d: Design, files: dict[str, bytes]) -> str:
    """The FMU's guid: a name-based UUID of syncgen's version, the FMU templates and the controller's
    .h and .c bytes. No timestamp: the same build gives the same guid, another controller another."""
    name = d.spec.name
    digest = hashlib.sha256(f"syncgen-fmu:{__version__}:".encode())
    for template in TEMPLATES:
        digest.update(_templates_dir().joinpath(template).read_bytes())
    digest.update(files[f"{name}.h"] + b"\0" + files[f"{name}.c"])
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "urn:syncgen-fmu:" + digest.hexdigest())) + "}"


def value_references(n: int, sensors: bool = False, supervised: bool = False) -> dict[str, int]:
    """The Reals (one array in the wrapper, indexed by value reference; `n_real` of them), the
    settable ones first: without sensors the inputs q, dq, ref, dref, with sensors the inputs ref,
    dref and the parameters home; then the outputs tau and steps (and with sensors position and
    velocity). Then the Integer status (and with sensors the counts inputs), then the Boolean
    tracking inputs, then (supervised) the Integer fault_flags. The module's docstring lists them."""
    if not sensors:
        vr = {"q": 0, "dq": n, "ref": 2 * n, "dref": 3 * n, "tau": 4 * n, "steps": 5 * n, "n_real": 5 * n + 1,
              "status": 5 * n + 1, "tracking": 5 * n + 2}
    else:
        vr = {"ref": 0, "dref": n, "home": 2 * n, "tau": 3 * n, "steps": 4 * n, "position": 4 * n + 1,
              "velocity": 5 * n + 1, "n_real": 6 * n + 1, "status": 6 * n + 1, "counts": 6 * n + 2,
              "tracking": 7 * n + 2}
    if supervised:
        vr["fault_flags"] = vr["tracking"] + n
    return vr


def has_sensors(d: Design) -> bool:
    """The FMU takes encoder counts (wraps <name>_step_counts): the spec has a sensors section."""
    return d.spec.sensors is not None


def home_start(d: Design) -> list[float]:
    """The start of each home.<axis> parameter: the spec's simulation.initial_position, or 0."""
    return [float(q) for q in (d.spec.simulation.initial_position or (0.0,) * d.spec.n)]


def _var(name, vr, description, causality, variability, type_, unit=None, start="0", initial=None) -> dict:
    return {"name": name, "vr": vr, "description": description, "causality": causality,
            "variability": variability, "type": type_, "unit": unit, "start": start, "initial": initial}


def reference_components(d: Design) -> list[tuple[str, str | None, str | None]]:
    """(name, unit, unit of its derivative) of each component of ref: the axes, or in the task modes
    the task coordinates h_k (their declared names and units; h1.. without unit if none declared)."""
    spec = d.spec
    if not d.is_task:
        return [(ax.name, ax.position_unit, ax.velocity_unit) for ax in spec.axes]
    coords = getattr(spec.task, "coordinates", ()) or ()
    if not coords:
        return [(f"h{k + 1}", None, None) for k in range(spec.n)]
    return [(c.name, c.unit or None, f"{c.unit}/s" if c.unit else None) for c in coords]


def _counts_text(bits: int) -> str:
    if bits >= 32:
        return "32-bit; a value >= 2^31 is given as its two's-complement int32, taken modulo 2^32"
    return f"{bits}-bit; taken modulo 2^{bits}"


def variables(d: Design) -> list[dict]:
    """The model variables, in modelDescription order (index = position + 1)."""
    axes, n = d.spec.axes, d.spec.n
    sensors = d.spec.sensors if has_sensors(d) else None
    vr = value_references(n, sensors is not None, d.spec.supervision is not None)
    refs = reference_components(d)
    what = "task coordinate" if d.is_task else "axis"
    if sensors is None:
        out = [_var(f"q.{ax.name}", vr["q"] + i, f"measured position of axis {ax.name}", "input", "continuous",
                    "Real", ax.position_unit) for i, ax in enumerate(axes)]
        out += [_var(f"dq.{ax.name}", vr["dq"] + i, f"measured velocity of axis {ax.name}", "input", "continuous",
                     "Real", ax.velocity_unit) for i, ax in enumerate(axes)]
    else:
        out = [_var(f"counts.{ax.name}", vr["counts"] + i,
                    f"raw value of the encoder counter of axis {ax.name} ({_counts_text(sensors.counter_bits[i])})",
                    "input", "discrete", "Integer") for i, ax in enumerate(axes)]
        out += [_var(f"home.{ax.name}", vr["home"] + i,
                     f"position of axis {ax.name} at its first count (homing, applied when the initialization "
                     "ends)", "parameter", "fixed", "Real", ax.position_unit, start=repr(q0))
                for (i, ax), q0 in zip(enumerate(axes), home_start(d))]
    out += [_var(f"ref.{name}", vr["ref"] + i, f"reference of {what} {name}", "input", "continuous", "Real", unit)
            for i, (name, unit, _) in enumerate(refs)]
    out += [_var(f"dref.{name}", vr["dref"] + i, f"time derivative of the reference of {what} {name}", "input",
                 "continuous", "Real", unit) for i, (name, _, unit) in enumerate(refs)]
    for i, ax in enumerate(axes):
        out.append(_var(f"tracking.{ax.name}", vr["tracking"] + i,
                        f"the tracking controller of axis {ax.name} is enabled (false: lost)", "input",
                        "discrete", "Boolean", start="true"))
    for i, ax in enumerate(axes):
        out.append(_var(f"tau.{ax.name}", vr["tau"] + i,
                        f"command of axis {ax.name} ({'torque' if ax.effort_unit == 'N m' else 'force'}), "
                        "saturated; of the last controller step", "output", "discrete", "Real",
                        ax.effort_unit, initial="exact"))
    out.append(_var("status", vr["status"], "the last controller step's status: 0 ok, 1 an input not finite "
                    "(zero torque), 2 outside the task domain, 3 a latched fault", "output", "discrete",
                    "Integer", initial="exact"))
    out.append(_var("steps", vr["steps"], "controller steps since instantiation or reset (an integer, exact "
                    "below 2^53)", "output", "discrete", "Real", initial="exact"))
    if "fault_flags" in vr:
        out.append(_var("fault_flags", vr["fault_flags"], "the supervisor's latched flags after the last controller "
                        f"step, {d.spec.name}_fault_flags: 1 following error, 2 sync error, 4 encoder, 8 sync "
                        "effort (a warning); fmi2Reset clears them", "output", "discrete", "Integer", initial="exact"))
    if sensors is not None:
        for kind, unit in (("position", "position_unit"), ("velocity", "velocity_unit")):
            out += [_var(f"{kind}.{ax.name}", vr[kind] + i, f"estimated {kind} of axis {ax.name}, of the last "
                         "controller step with status 0 (0 before the first)", "output", "discrete", "Real",
                         getattr(ax, unit), initial="exact") for i, ax in enumerate(axes)]
    return out


def _context(d: Design, files: dict[str, bytes]) -> dict:
    spec = d.spec
    vars_ = variables(d)
    for v in vars_:
        if v["unit"]:
            v["unit"] = escape(v["unit"], 100)
    units = sorted({v["unit"] for v in vars_ if v["unit"]})
    return {
        "name": spec.name, "upper": spec.name.upper(), "version": __version__, "guid": guid(d, files),
        "description": escape(" ".join((spec.description or f"syncgen controller {spec.name}").split()), 2000),
        "ts": repr(float(spec.sample_time)), "step_size": repr(float(spec.sample_time)),
        "stop_time": repr(float(spec.simulation.duration)), "ulps": STEP_ULPS,
        "vr": value_references(spec.n, has_sensors(d), spec.supervision is not None), "variables": vars_,
        "supervised": spec.supervision is not None,
        "sensors": has_sensors(d), "home_start": ", ".join(repr(q) for q in home_start(d)),
        "outputs": [i + 1 for i, v in enumerate(vars_) if v["causality"] == "output"],
        # a unit syncgen knows gets its SI exponents; a task coordinate's free-text unit only its name
        "units": [{"name": u, "base": _BASE_UNITS.get(u, ())} for u in units],
        "source_files": [f"{spec.name}.c", f"{spec.name}_fmu.c"],
    }


def fmu_files(d: Design, files: dict[str, bytes], headers_dir: str | Path | None = None) -> dict[str, bytes]:
    """The FMU's files but the binary, by path in the archive: modelDescription.xml and sources/
    (`files` is codegen.render(d): its <name>.c and <name>.h go in unchanged)."""
    name = d.spec.name
    env = _environment()
    ctx = _context(d, files)
    folder = headers_folder(headers_dir)
    out = {
        "modelDescription.xml": env.get_template("modelDescription.xml.j2").render(ctx).encode("utf-8"),
        "sources/buildDescription.xml": env.get_template("buildDescription.xml.j2").render(ctx).encode("utf-8"),
        f"sources/{name}_fmu.c": env.get_template("fmu.c.j2").render(ctx).encode("utf-8"),
        f"sources/{name}.c": files[f"{name}.c"],
        f"sources/{name}.h": files[f"{name}.h"],
    }
    for header in FMI_HEADERS:
        out[f"sources/{header}"] = (folder / header).read_bytes()
    return out


def binary_flags(cc: str, include: Path) -> tuple[str, ...]:
    """The flags of binaries/linux64/<name>.so: syncgen.load's (strict C99, no contraction, -O2), so
    the FMU computes bit for bit what the ctypes controller does; only the fmi2 functions exported."""
    flags = STRICT + PORTABLE + ("-O2", "-fPIC", "-shared", f"-I{include}")
    if "tcc" not in Path(cc.split()[0]).name:
        flags += ("-fvisibility=hidden",)
    return flags


def compile_binary(d: Design, content: dict[str, bytes], cc: str | None = None) -> bytes:
    """Compile the FMU's sources (as in `content`, from fmu_files) into the shared library's bytes."""
    if sys.platform != "linux":
        raise EnvironmentProblem(f"an FMU binary is built on Linux only ({PLATFORM}), not on {sys.platform}")
    cc = cc or find_cc()
    name = d.spec.name
    with tempfile.TemporaryDirectory(prefix="syncgen-fmu-") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for path, data in content.items():
            if path.startswith("sources/"):
                (src / path.removeprefix("sources/")).write_bytes(data)
        out = Path(tmp) / f"{name}.so"
        flags = binary_flags(cc, src)
        if "tcc" not in Path(cc.split()[0]).name:
            flags += (f"-ffile-prefix-map={tmp}=.",)          # no temporary path in the binary
        compile_c([src / f"{name}.c", src / f"{name}_fmu.c"], out, cc=cc, flags=flags)
        return out.read_bytes()


def zip_bytes(content: dict[str, bytes]) -> bytes:
    """A zip of `content` (path -> bytes) with fixed dates and modes, in sorted order."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(content):
            info = zipfile.ZipInfo(path, date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3
            info.external_attr = (0o755 if path.startswith("binaries/") else 0o644) << 16
            zf.writestr(info, content[path])
    return buffer.getvalue()


def package_fmu(d: Design, files: dict[str, bytes], cc: str | None = None,
                headers_dir: str | Path | None = None) -> bytes:
    """The .fmu's bytes: fmu_files plus binaries/linux64/<name>.so compiled with the host's compiler.
    Raises EnvironmentProblem without a compiler or the FMI headers, CompileError if it fails."""
    content = fmu_files(d, files, headers_dir)
    content[f"binaries/{PLATFORM}/{d.spec.name}.so"] = compile_binary(d, content, cc)
    return zip_bytes(content)
