"""Rendering: the templates around the design's C kernel, one table of outputs.

Needs neither YAML nor CasADi: everything comes from the frozen `Design` the design stage hands in
(read only through its public fields). The templates only loop over values prepared here
(`_context`). Writing the folder is `output.py`'s.
"""

from __future__ import annotations

import hashlib
import json
import math
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import jinja2

from ..spec.model import Law, Mode
from ..version import __version__
from .ctext import real_literal
from .output import MANIFEST

if TYPE_CHECKING:                     # the type only: emission never imports the design stage
    from ..design.law import Design

COULOMB_WIDTH = 0.01   # rad/s: Coulomb friction is c tanh(w / COULOMB_WIDTH) in the simulation
RIG_COUNTS_PER_RAD = 14016.0   # the paper's rig's encoder, when the spec declares none

# (template, output file name pattern): the one table of outputs
OUTPUTS = (
    ("controller.h.j2", "{name}.h"),
    ("controller.c.j2", "{name}.c"),
    ("sim.c.j2", "{name}_sim.c"),
    ("CMakeLists.txt.j2", "CMakeLists.txt"),
    ("make.mk.j2", "{name}.mk"),
)


def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(resources.files("syncgen.templates"))),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
        keep_trailing_newline=True, autoescape=False)


def _law_text(d: Design) -> str:
    spec = d.spec
    mode = spec.coupling.mode
    error = {Mode.TRACKING: "e_z = q - ref (G = I)",
             Mode.SYNC: "e_z = T (q - ref) (G = T)",
             Mode.COUPLED_ERROR: "e_z = Omega (q - ref), Omega = I + alpha S T (G = Omega)",
             Mode.COUPLED_CONTROL: "tracking loop on e = q - ref and sync loop on e_s = T e, "
                                   "tau = A_n f_q + lambda A_n T^-1 f_s + tauhat",
             Mode.TASK: "e_z = h(q) - ref (G = J(q))",
             Mode.TASK_SYNC: "e_z = T (h(q) - ref) (G = T J(q))",
             Mode.TASK_COUPLED_ERROR: "e_z = Omega (h(q) - ref), Omega = I + alpha S T (G = Omega J(q))"}[mode]
    if d.is_task:
        h = (f"h = {list(map(list, spec.task.matrix))} q" if spec.task.matrix else
             "h = [" + "; ".join(spec.task.h) + "] with " + ", ".join(f"{k} = {v:g}" for k, v in spec.task.constants))
        error += f"; {h}; tau_con = A_n G(q)^-1 (f_z - G dJ/dt dq)"
    law = spec.control.law
    psi = {Law.LINEAR: "K sigma", Law.SLIDING: "U sat(sigma / phi)" if law.boundary_layer else "U sign(sigma)",
           Law.FINITE_TIME: "K |sigma|^rho sign(sigma)" + (", linear inside phi" if law.boundary_layer else "")}
    dob = "with a disturbance observer per axis" if spec.dob_gain else "without disturbance observer"
    return f"{error}; sigma = C e_z + de_z; Psi = {psi[law.type]}; {dob}."


def _real_doc(real: str) -> str:
    if real == "float":
        return ("real = float: every literal carries the f suffix and the math functions are the float ones\n"
                " * (sqrtf, fabsf, fminf, ...): nothing is promoted to double, a single-precision FPU\n"
                " * suffices (Cortex-M4F: -mfloat-abi=hard -mfpu=fpv4-sp-d16).")
    return ("real = double: on an MCU without a double-precision FPU (Cortex-M4F) this arithmetic runs\n"
            " * in software; real: float in the spec gives single-precision code.")


def _precision_doc(real: str, counts_per_rad: float | None) -> str:
    """Why the first operation on q is q - ref (documented in the generated .c)."""
    counts = counts_per_rad or RIG_COUNTS_PER_RAD
    text = ("the position enters the law only as the error e = q[i] - ref[i], formed first, before\n"
            " * any gain or coupling matrix multiplies it: two nearby positions cancel exactly (Sterbenz)\n"
            " * and only the small error is carried on, whatever the absolute position. Keep that order\n"
            " * (C q - C ref would lose the error in the rounding of two large products).")
    if real == "float":
        spacing = 2.0 ** (math.frexp(1000.0)[1] - 24)          # float's spacing at 1000: 2^-14
        text += ("\n * With float, what remains is the rounding of q and ref themselves: their spacing is\n"
                 f" * {spacing:.2g} rad at |q| = 1000 rad, under one encoder count (1/{counts:g} rad ="
                 f" {1.0 / counts:.2g} rad).")
    return text


def _join(values, fmt=repr) -> str:
    return ", ".join(fmt(float(v)) for v in values)


def _context(d: Design) -> dict:
    spec = d.spec
    name, n, ts = spec.name, spec.n, spec.sample_time
    sim = spec.simulation
    plant = sim.plant
    generation = hashlib.sha256(f"{__version__}:{d.casadi_version}:{spec.sha256}".encode()).hexdigest()[:8]
    one, zero = real_literal(1.0, spec.real), real_literal(0.0, spec.real)
    coupled_control = spec.coupling.mode is Mode.COUPLED_CONTROL
    reenable = next((b for b in d.blocks if b.name == d.reenable_block), None)
    if reenable is not None:
        reenable_doc = "Re-enabling restarts that axis's tracking observer from a zero estimate (bumpless)."
    else:
        reenable_doc = ("In this mode the loop's observer keeps running while an axis is lost (it is fed the "
                        "torque actually applied), so re-enabling restarts nothing.")
    steps = int(round(sim.duration / ts))
    record_every = max(1, int(round(sim.record_interval / ts)))
    events = [{"step": max(0, math.ceil(ev.at / ts - 1e-9)), "axis": ev.axis,
               "enabled": 1 if ev.tracking == "restored" else 0} for ev in sim.events]
    velocity_filter = -math.expm1(-sim.sensors.bandwidth * ts) if sim.sensors.velocity == "filtered_difference" else 0
    task = d.task_check
    domain = [f"{ax.name} in [{lo:.17g}, {hi:.17g}] rad" for ax, (lo, hi) in zip(spec.axes, spec.task.domain)
              if not (math.isinf(lo) and math.isinf(hi))] if task else []
    return {
        "task": task is not None, "domain": domain or ["(no bounds declared)"],
        "regularity_min": real_literal(task.regularity_min, spec.real) if task else "",
        "ref_doc": "h_ref, the task reference" if task else "q_ref",
        "status2_doc": (f", or {name.upper()}_OUTSIDE_DOMAIN (q outside the domain or J(q) near-singular: zero "
                        "torque, state untouched)") if task else "",
        "initial_position": _join(spec.simulation.initial_position or [0.0] * n),
        "ref_offset": _join(sim.reference.offset or [0.0] * n),
        "ref_phase": _join(sim.reference.phase or [0.0] * n),
        "name": name, "upper": name.upper(), "version": __version__, "n": n, "n_states": d.n_states,
        "spec_file": Path(spec.source).name, "sha256": spec.sha256, "generation": generation,
        "real": spec.real, "mode_text": f"mode {spec.coupling.mode.value}"
                                        + (f" (T = {spec.coupling.matrix_name})" if spec.coupling.matrix_name else ""),
        "sample_time_text": f"{ts:g}", "sample_time_literal": real_literal(ts, spec.real),
        "blocks": d.blocks, "one": one, "zero": zero,
        "step_indent": " " * len(f"int {name}_step("), "law_indent": " " * len(f"static void {name}__law("),
        "kernel": d.kernel.body, "operations": d.kernel.operations, "calls": d.kernel.calls,
        # inputs tested explicitly: those the emitter cannot prove to reach chk, and in the task modes all
        # (a finite q outside the domain can give non-finite results: status 2, told from a bad input)
        "checked_inputs": [v for v in ("q", "dq", "ref", "dref") if task is not None or v not in d.kernel.carried],
        "carried_inputs": [v for v in ("q", "dq", "ref", "dref") if task is None and v in d.kernel.carried],
        "law_text": _law_text(d), "real_doc": _real_doc(spec.real),
        "precision_doc": (_precision_doc(spec.real, sim.sensors.encoder_counts_per_rad) if not d.is_task else
                          "the task error e = h(q) - ref is formed from h(q), computed from q in the real type."),
        "enable_scope": " (in coupled control: only its tracking loop's part)" if coupled_control else "",
        "reenable_doc": reenable_doc, "reenable_offset": reenable.offset if reenable else None,
        # validation simulation
        "axes": [ax.name for ax in spec.axes], "ts": repr(ts), "steps": steps, "record_every": record_every,
        "coulomb_width": repr(COULOMB_WIDTH),
        "inertia": _join(ax.inertia * s for ax, s in zip(spec.axes, plant.inertia_scale)),
        "viscous": _join(plant.viscous), "coulomb": _join(plant.coulomb), "load": _join(plant.load),
        "step_torque": _join(plant.step_disturbance.torque if plant.step_disturbance else [0.0] * n),
        "step_at": repr(plant.step_disturbance.at if plant.step_disturbance else -1.0),
        "spring": repr(plant.coupling_stiffness),
        "ref_value": _join(sim.reference.value), "ref_frequency": repr(sim.reference.frequency),
        "counts_per_rad": repr(float(sim.sensors.encoder_counts_per_rad or 0.0)),
        "velocity_filter": repr(float(velocity_filter)), "events": events,
    }


def render(d: Design) -> dict[str, bytes]:
    """Every output file's name and bytes; the same design gives the same bytes."""
    env = _environment()
    ctx = _context(d)
    files = {pattern.format(name=d.spec.name): env.get_template(template).render(ctx).encode("utf-8")
             for template, pattern in OUTPUTS}
    manifest = {
        "syncgen": __version__, "casadi": d.casadi_version, "name": d.spec.name,
        "spec": Path(d.spec.source).name, "spec_sha256": d.spec.sha256, "description": d.spec.description,
        "mode": d.spec.coupling.mode.value, "n_axes": d.spec.n, "real": d.spec.real,
        "sample_time": d.spec.sample_time, "step_operations": d.kernel.operations,
        "step_other_operations": d.kernel.calls,
        "files": {fname: hashlib.sha256(data).hexdigest() for fname, data in sorted(files.items())},
    }
    files[MANIFEST] = (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode("utf-8")
    return files
