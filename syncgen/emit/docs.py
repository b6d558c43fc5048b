"""The prose of the generated comments: the law, the numerics, the units, the sample period.

Every piece of free text that comes from a spec (task expressions, task coordinate units) passes
through `ctext.comment_text`, so no spec can end a comment early or reach the preprocessor.
"""

from __future__ import annotations

import math
from fractions import Fraction

from ..spec.model import Law, Mode, Spec
from .ctext import comment_text, real_literal

RIG_COUNTS_PER_RAD = 14016.0   # the paper's rig's encoder, when the spec declares none

_ERRORS = {Mode.TRACKING: "e_z = q - ref (G = I)",
           Mode.SYNC: "e_z = T (q - ref) (G = T)",
           Mode.COUPLED_ERROR: "e_z = Omega (q - ref), Omega = I + alpha S T (G = Omega)",
           Mode.COUPLED_CONTROL: "tracking loop on e = q - ref and sync loop on e_s = T e, "
                                 "tau = A_n f_q + lambda A_n T^-1 f_s + tauhat",
           Mode.TASK: "e_z = h(q) - ref (G = J(q))",
           Mode.TASK_SYNC: "e_z = T (h(q) - ref) (G = T J(q))",
           Mode.TASK_COUPLED_ERROR: "e_z = Omega (h(q) - ref), Omega = I + alpha S T (G = Omega J(q))"}


def law_text(spec: Spec, is_task: bool) -> str:
    error = _ERRORS[spec.coupling.mode]
    if is_task:
        h = (f"h = {list(map(list, spec.task.matrix))} q" if spec.task.matrix else
             "h = [" + "; ".join(spec.task.h) + "] with " + ", ".join(f"{k} = {v:g}" for k, v in spec.task.constants))
        error += f"; {h}; tau_con = A_n G(q)^-1 (f_z - G dJ/dt dq)"
    law = spec.control.law
    sliding = "U sat(sigma / phi)" if law.boundary_layer else "U sign(sigma)"
    if law.discretization == "implicit":
        sliding = ("U sat(sigma / (phi + beta U))" if law.boundary_layer else "U sat(sigma / (beta U))") + \
            " (implicit: beta = Ts (1 + C Ts / 2), fhat = -Ts C de_z / beta + rhat" + \
            (", rhat the last sample's residual)" if law.compensation == "one_sample" else ")")
    psi = {Law.LINEAR: "K sigma", Law.SLIDING: sliding,
           Law.FINITE_TIME: "K |sigma|^rho sign(sigma)" + (", linear inside phi" if law.boundary_layer else "")}
    dob = "with a disturbance observer per axis" if spec.dob_gain else "without disturbance observer"
    return comment_text(f"{error}; sigma = C e_z + de_z; Psi = {psi[law.type]}; {dob}.")


def real_doc(real: str) -> str:
    if real == "float":
        return ("real = float: every literal carries the f suffix and the math functions are the float ones\n"
                " * (sqrtf, fabsf, fminf, ...): nothing is promoted to double, a single-precision FPU\n"
                " * suffices (Cortex-M4F: -mfloat-abi=hard -mfpu=fpv4-sp-d16).")
    return ("real = double: on an MCU without a double-precision FPU (Cortex-M4F) this arithmetic runs\n"
            " * in software; real: float in the spec gives single-precision code.")


def _position_unit(spec: Spec) -> str:
    units = {ax.position_unit for ax in spec.axes}
    return units.pop() if len(units) == 1 else "position unit"


def precision_doc(spec: Spec, is_task: bool) -> str:
    """Why the first operation on q is q - ref (documented in the generated .c)."""
    if is_task:
        return "the task error e = h(q) - ref is formed from h(q), computed from q in the real type."
    text = ("the position enters the law only as the error e = q[i] - ref[i], formed first, before\n"
            " * any gain or coupling matrix multiplies it: two nearby positions cancel exactly (Sterbenz)\n"
            " * and only the small error is carried on, whatever the absolute position. Keep that order\n"
            " * (C q - C ref would lose the error in the rounding of two large products).")
    if spec.real == "float":
        unit = _position_unit(spec)
        counts = min(spec.sensors.counts_per_unit) if spec.sensors else RIG_COUNTS_PER_RAD
        spacing = 2.0 ** (math.frexp(1000.0)[1] - 24)          # float's spacing at 1000: 2^-14
        text += ("\n * With float, what remains is the rounding of q and ref themselves: their spacing is\n"
                 f" * {spacing:.2g} {unit} at |q| = 1000 {unit}, under one encoder count (1/{counts:g} {unit} ="
                 f" {1.0 / counts:.2g} {unit}).")
    return text


ESTIMATOR_DOC = {"difference": "the backward difference of the counts through a first-order filter",
                 "pll": "a critically damped second-order tracking loop",
                 "observer": "a model-based observer of position, velocity and disturbance fed the applied torque"}


def sensors(spec: Spec, n_torque: int) -> dict:
    """The header's and the .c's text and tables of the sensors section (per axis)."""
    sn = spec.sensors
    bits = sorted(set(sn.counter_bits))
    return {
        "estimator_doc": f"{sn.estimator}: {ESTIMATOR_DOC[sn.estimator]}",
        "bits_doc": " or ".join(f"{b}-bit" for b in bits) + " counters, as the spec declares per axis",
        "axes_doc": [f"{ax.name}: {c:.10g} counts per {ax.position_unit} (one count {1.0 / c:.4g} {ax.position_unit}), "
                     f"{b}-bit counter, direction {d:+d}, estimator bandwidth {bw:g} 1/s"
                     for ax, c, b, d, bw in zip(spec.axes, sn.counts_per_unit, sn.counter_bits, sn.direction,
                                                sn.bandwidth)],
        "count": ", ".join(real_literal(1.0 / c, spec.real) for c in sn.counts_per_unit),
        "mask": ", ".join(f"0x{(1 << b) - 1:X}U" for b in sn.counter_bits),
        "half": ", ".join(f"0x{1 << (b - 1):X}U" for b in sn.counter_bits),
        "direction": ", ".join(str(d) for d in sn.direction),
    }


def units(spec: Spec, is_task: bool) -> dict:
    """The units of the header's comments, from each axis's motion and the task coordinates."""
    axes = spec.axes
    kinds = {ax.motion for ax in axes}
    if len(kinds) == 1:
        ax = axes[0]
        effort = "torques" if ax.effort_unit == "N m" else "forces"
        units_doc = [f"Units: positions {ax.position_unit}, velocities {ax.velocity_unit}, {effort} "
                     f"{ax.effort_unit} (every axis {ax.motion})."]
        tau_doc = f"the {effort[:-1]} command tau ({ax.effort_unit})"
    else:
        units_doc = ["Units per axis (position, velocity, torque or force):"]
        units_doc += [f"  {ax.name} ({ax.motion}): {ax.position_unit}, {ax.velocity_unit}, {ax.effort_unit}"
                      for ax in axes]
        tau_doc = "the command tau (a torque in N m on a rotary axis, a force in N on a linear one)"
    if is_task:
        coords = spec.task.coordinates or ()
        shown = [f"{c.name} [{c.unit}]" if c.unit else c.name for c in coords] if coords else \
            [f"h{k + 1}" for k in range(spec.n)]
        ref_doc = "h_ref, the task reference, in the task coordinates " + ", ".join(shown)
        units_doc.append("ref and dref are in the task coordinates h(q), not per axis.")
    else:
        ref_doc = "q_ref, in the axes' position units"
    return {"units_doc": [comment_text(line) for line in units_doc], "tau_doc": comment_text(tau_doc),
            "ref_doc": comment_text(ref_doc), "dref_doc": "its time derivative dref (the same units per second)"}


def period(ts: float) -> dict:
    """The sample period as integers, for timer set-up without floating point.

    NUM / DEN seconds: the fraction of smallest denominator (below 2^32, so that both fit an
    unsigned long everywhere) whose nearest double is the spec's sample time (28.5e-6 s:
    57 / 2000000; 1/35000 s, written 2.857142857142857e-05: 1 / 35000); if there is none, the
    nearest whole number of ns over 10^9 (`exact` False). NS: the period in nanoseconds, exact when
    the fraction is a whole number of ns, else rounded to the nearest (1/35000 s: 28571 ns)."""
    bounds = [10 ** k for k in range(10)] + [2 ** 32 - 1]
    frac = next((f for b in bounds for f in [Fraction(ts).limit_denominator(b)] if float(f) == ts), None)
    exact = frac is not None
    if frac is None:
        frac = Fraction(round(Fraction(ts) * 10 ** 9), 10 ** 9)
    ns = frac * 10 ** 9
    ns_exact = exact and ns.denominator == 1
    ns_text = (f"exactly {int(ns)} ns" if ns_exact else
               f"{float(Fraction(ts) * 10 ** 9):.9g} ns, rounded to the nearest ns")
    frac_text = ("the fraction of smallest denominator that rounds to the spec's sample time" if exact else
                 "the spec's sample time rounded to the nearest ns (no fraction with a denominator below 2^32 "
                 "rounds to it)")
    return {"num": frac.numerator, "den": frac.denominator, "ns": max(1, round(ns)), "ns_doc": ns_text,
            "ns_exact": ns_exact, "exact": exact, "frac_doc": frac_text}
