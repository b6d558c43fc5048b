"""Rendering: the templates around the design's C kernel, one table of outputs.

Needs neither YAML nor CasADi: everything comes from the frozen `Design` the design stage hands in
(read only through its public fields). The templates only loop over values prepared here
(`_context`). Writing the folder is `output.py`'s.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import jinja2

from ..errors import SpecError
from ..spec.model import STEADY_WINDOW, Mode
from ..version import __version__
from . import docs, simmetrics
from .ctext import comment_text, real_literal
from .identity import generation_id, meaning_sha256
from .output import MANIFEST

if TYPE_CHECKING:                     # the type only: emission never imports the design stage
    from ..synthesis.law import Design

COULOMB_WIDTH = 0.01   # rad/s: Coulomb friction is c tanh(w / COULOMB_WIDTH) in the simulation

# (template, output file name pattern): the one table of outputs
OUTPUTS = (
    ("controller.h.j2", "{name}.h"),
    ("controller.c.j2", "{name}.c"),
    ("sim.c.j2", "{name}_sim.c"),
    ("CMakeLists.txt.j2", "CMakeLists.txt"),
    ("make.mk.j2", "{name}.mk"),
)


def _environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(resources.files("syncgen.templates"))),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
        keep_trailing_newline=True, autoescape=False)
    env.filters["comment"] = comment_text      # any text shown inside a C comment
    return env


_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _check_names(spec) -> None:
    """Names reach C, make, CMake and the output path as they are: only C identifiers may (the
    loader refuses others; this is the last line, for a Spec built in code)."""
    names = [("name", spec.name)] + [(f"axes[{k}].name", ax.name) for k, ax in enumerate(spec.axes)]
    if spec.task is not None:
        names += [(f"task.coordinates[{k}].name", c.name) for k, c in enumerate(spec.task.coordinates or ())]
    for path, value in names:
        if not isinstance(value, str) or not _IDENTIFIER.fullmatch(value):
            raise SpecError(f"must be a C identifier, got {value!r}", path=path, source=spec.source)
    if spec.real not in ("float", "double"):
        raise SpecError(f"must be float or double, got {spec.real!r}", path="real", source=spec.source)


def _join(values, fmt=repr) -> str:
    return ", ".join(fmt(float(v)) for v in values)


_EVENT_KINDS = {"lost": "TRACKING_LOST", "restored": "TRACKING_RESTORED", "drive_lost": "DRIVE_LOST",
                "encoder_frozen": "ENCODER_FROZEN", "jam": "JAM", "binding": "BINDING"}


def _events(sim, ts: float) -> tuple[list[dict], int]:
    """The simulation's events for <name>_sim.c (the step each happens at, its kind's C name), and the
    step of the first fault event (-1: none)."""
    events = [{"step": max(0, math.ceil(ev.at / ts - 1e-9)), "axis": ev.axis,
               "kind": _EVENT_KINDS[ev.tracking or ev.fault], "torque": repr(float(ev.torque))} for ev in sim.events]
    return events, next((e["step"] for e, ev in zip(events, sim.events) if ev.fault is not None), -1)


def _context(d: Design) -> dict:
    spec = d.spec
    name, n, ts = spec.name, spec.n, spec.sample_time
    sim = spec.simulation
    plant = sim.plant
    _check_names(spec)
    one, zero = real_literal(1.0, spec.real), real_literal(0.0, spec.real)
    coupled_control = spec.coupling.mode is Mode.COUPLED_CONTROL
    reenable = next((b for b in d.blocks if b.name == d.reenable_block), None)
    if reenable is not None:
        reenable_doc = "Re-enabling restarts that axis's tracking observer from a zero estimate (bumpless)."
    else:
        reenable_doc = ("In this mode the loop's observer keeps running while an axis is lost (it is fed the "
                        "torque actually applied), so re-enabling restarts nothing.")
    steps = int(round(sim.duration / ts))
    steady_from = max(0, math.ceil(steps - STEADY_WINDOW / ts - 1e-9))      # the first step of the last second
    record_every = max(1, int(round(sim.record_interval / ts)))
    events, first_fault = _events(sim, ts)
    est = d.estimator
    sensors = False
    if est is not None:
        sensors = {**docs.sensors(spec, est.n_torque), "kernel": d.estimator_kernel.body,
                   "form": d.estimator_kernel.form,
                   "operations": d.estimator_kernel.operations, "calls": d.estimator_kernel.calls}
    supervision = _supervision(d) if d.supervisor is not None else False
    task = d.task_check
    domain = [f"{ax.name} in [{lo:.17g}, {hi:.17g}] {ax.position_unit}" for ax, (lo, hi) in zip(spec.axes, spec.task.domain)
              if not (math.isinf(lo) and math.isinf(hi))] if task else []
    return {
        "task": task is not None, "domain": domain or ["(no bounds declared)"],
        "regularity_min": real_literal(task.regularity_min, spec.real) if task else "",
        **docs.units(spec, task is not None), "period": docs.period(ts),
        "status2_doc": ((f",\n * or {name.upper()}_OUTSIDE_DOMAIN (q outside the domain or J(q) near-singular: "
                         + ("the supervisor's safe output" if supervision else "zero command") + ", state untouched)")
                        if task else "")
                       + (f",\n * or {name.upper()}_FAULT (a latched fault: the safe output; see {name}_fault_flags)"
                          if supervision else ""),
        "supervision": supervision, "sup_indent": " " * len(f"static void {name}__supervise("),
        "initial_position": _join(spec.simulation.initial_position or [0.0] * n),
        "ref_offset": _join(sim.reference.offset or [0.0] * n),
        "ref_phase": _join(sim.reference.phase or [0.0] * n),
        "name": name, "upper": name.upper(), "version": __version__, "n": n, "n_states": d.n_states,
        "meaning": meaning_sha256(spec), "generation": generation_id(spec, __version__, d.casadi_version),
        "real": spec.real, "mode_text": f"mode {spec.coupling.mode.value}"
                                        + (f" (T = {spec.coupling.matrix_name})" if spec.coupling.matrix_name else ""),
        "sample_time_text": f"{ts:g}", "sample_time_literal": real_literal(ts, spec.real),
        "blocks": d.blocks, "one": one, "zero": zero,
        "step_indent": " " * len(f"int {name}_step("), "law_indent": " " * len(f"static void {name}__law("),
        "counts_indent": " " * len(f"int {name}_step_counts("), "control_indent": " " * len(f"static int {name}__control("),
        "est_indent": " " * len(f"static void {name}__estimate("),
        "sensors": sensors, "n_law": d.n_law_states, "n_est": d.n_states - d.n_law_states,
        "n_torque": est.n_torque if est else 0, "compensates": bool(est and est.compensates),
        "zeros": ", ".join([zero] * n), "word_real": real_literal(2.0 ** 24, spec.real),
        "kernel": d.kernel.body, "operations": d.kernel.operations, "calls": d.kernel.calls, "law_form": d.kernel.form,
        # inputs tested explicitly: those the emitter cannot prove to reach chk, and in the task modes all
        # (a finite q outside the domain can give non-finite results: status 2, told from a bad input)
        "checked_inputs": [v for v in ("q", "dq", "ref", "dref") if task is not None or v not in d.kernel.carried],
        "carried_inputs": [v for v in ("q", "dq", "ref", "dref") if task is None and v in d.kernel.carried],
        "law_text": docs.law_text(spec, d.is_task), "real_doc": docs.real_doc(spec.real),
        "precision_doc": docs.precision_doc(spec, d.is_task),
        "enable_scope": " (in coupled control: only its tracking loop's part)" if coupled_control else "",
        "reenable_doc": reenable_doc, "reenable_offset": reenable.offset if reenable else None,
        # validation simulation
        "axes": [ax.name for ax in spec.axes], "ts": repr(ts), "steps": steps, "record_every": record_every,
        "steady_from": steady_from,
        "tau_limits": ", ".join(real_literal(ax.torque_limit or 0.0, spec.real) for ax in spec.axes),
        "coulomb_width": repr(COULOMB_WIDTH),
        "inertia": _join(ax.inertia * s for ax, s in zip(spec.axes, plant.inertia_scale)),
        "viscous": _join(plant.viscous), "coulomb": _join(plant.coulomb), "load": _join(plant.load),
        "step_torque": _join(plant.step_disturbance.torque if plant.step_disturbance else [0.0] * n),
        "step_at": repr(plant.step_disturbance.at if plant.step_disturbance else -1.0),
        "spring": repr(plant.coupling_stiffness), "compliant": _compliant(spec),
        "ref_value": _join(sim.reference.value), "ref_frequency": repr(sim.reference.frequency),
        "events": events, "first_fault_step": first_fault,
        "sim_counts_per_unit": _join(spec.sensors.counts_per_unit) if est else "",
        "sim_counter_mask": ", ".join(f"0x{(1 << b) - 1:X}UL" for b in spec.sensors.counter_bits) if est else "",
        "dynamics": d.dynamics.kernel if d.dynamics else False,     # its body, operations and calls
        "sim_direction": ", ".join(f"{d:d}.0" for d in spec.sensors.direction) if est else "",
        **simmetrics.context(spec),
    }


def _compliant(spec) -> dict | bool:
    """The two-mass drives of <name>_sim.c (sim_compliant.c.j2), or False when every axis is rigid (the rigid
    template, unchanged)."""
    plant = spec.simulation.plant
    if not plant.any_compliant:
        return False
    true = [ax.inertia * s for ax, s in zip(spec.axes, plant.inertia_scale)]
    return {"substeps": plant.substeps(tuple(true), spec.sample_time),
            "load_share": _join(j / a for j, a in zip(plant.load_inertia, true)),
            "stiffness": _join(plant.stiffness), "damping": _join(plant.damping),
            "encoder_load": ", ".join("1" if e == "load" else "0" for e in plant.encoder)}


def _supervision(d: Design) -> dict:
    """The supervisor's part of the templates' context: its kernel and the header's documentation."""
    spec, sup = d.spec, d.spec.supervision
    unit = [ax.position_unit for ax in spec.axes] if not d.is_task else [""] * spec.n
    limits = []
    if sup.following_error is not None:
        limits.append("following error |e_k| > " + ", ".join(
            f"{v:g} {u}".strip() for v, u in zip(sup.following_error, unit)) + " (per axis)")
    if sup.sync_error is not None:
        common = unit[0] if len(set(unit)) == 1 else ""
        limits.append(f"sync error max_k e_k - min_k e_k > {sup.sync_error:g} {common}".rstrip())
    if sup.count_jump is not None:
        limits.append("encoder: more than " + ", ".join(str(v) for v in sup.count_jump)
                      + " counts in one sample (per axis; step_counts only)")
    if sup.sync_effort is not None:
        limits.append(f"sync effort (a warning): max_k tau_k/L_k - min_k tau_k/L_k > {sup.sync_effort.fraction:g} "
                      f"for {sup.sync_effort.time:g} s")
    action = ("brake: tau_k = -sat(b_k w_k), b = " + ", ".join(f"{g:.6g}" for g in d.supervisor.brake_gain)
              + " (a_k x brake_rate), w_k the velocity the law uses") if sup.action == "brake" else "zero torque"
    k = d.supervisor_kernel
    return {"n_flags": d.supervisor.n_flags, "action_doc": action, "limits_doc": limits,
            "following_doc": "|e_k| above supervision.following_error" if sup.following_error else "not watched",
            "sync_doc": "max_k e_k - min_k e_k above supervision.sync_error" if sup.sync_error else "not watched",
            "encoder_doc": "a count jump above supervision.count_jump" if sup.count_jump else "not watched",
            "effort_doc": "the torque spread above supervision.sync_effort.fraction for its time"
                          if sup.sync_effort else "not watched",
            "bits": ", ".join(f"{spec.name.upper()}_FAULT_{kind.upper()}" for kind in d.supervisor.kinds),
            "kernel": k.body if k else "", "operations": k.operations if k else 0, "calls": k.calls if k else 0}


def _json_text(text: str) -> str:
    """Text that every JSON parser reads: a file name that is not valid Unicode (its undecodable
    bytes arrive as lone surrogates, which strict parsers refuse) shows those bytes as \\xNN."""
    try:
        text.encode("utf-8")
        return text
    except UnicodeEncodeError:
        try:
            return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
        except UnicodeEncodeError:                  # a surrogate no decoder made: shown as \udNNN
            return text.encode("utf-8", "backslashreplace").decode("utf-8")


def render(d: Design) -> dict[str, bytes]:
    """Every output file's name and bytes; the same design gives the same bytes."""
    env = _environment()
    ctx = _context(d)
    files = {pattern.format(name=d.spec.name): env.get_template(template).render(ctx).encode("utf-8")
             for template, pattern in OUTPUTS}
    manifest = {
        "syncgen": __version__, "casadi": d.casadi_version, "name": d.spec.name,
        "spec": _json_text(Path(d.spec.source).name), "spec_sha256": d.spec.sha256,
        "description": _json_text(d.spec.description),
        "spec_meaning_sha256": meaning_sha256(d.spec), "generation": generation_id(d.spec, __version__, d.casadi_version),
        "mode": d.spec.coupling.mode.value, "n_axes": d.spec.n, "real": d.spec.real,
        "sample_time": d.spec.sample_time, "step_operations": d.kernel.operations,
        "step_other_operations": d.kernel.calls,
        "files": {fname: hashlib.sha256(data).hexdigest() for fname, data in sorted(files.items())},
    }
    files[MANIFEST] = (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode("utf-8")
    return files


def with_files(files: dict[str, bytes], extra: dict[str, bytes]) -> dict[str, bytes]:
    """`files` (as render gives them) with `extra` added and listed in the manifest, so that the next
    build recognises them as syncgen's own (the FMU, for example)."""
    manifest = json.loads(files[MANIFEST])
    out = {**files, **extra}
    manifest["files"] = {fname: hashlib.sha256(data).hexdigest() for fname, data in sorted(out.items())
                         if fname != MANIFEST}
    out[MANIFEST] = (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode("utf-8")
    return out
