"""verify's chattering figures for the nonlinear laws (sliding, finite-time), from the validation simulation's
trace: how much the torque still moves from one recorded sample to the next at steady state, and (in the
configuration-space modes) the band sigma stays in. Info only: the figures compare the explicit and the
implicit discretization of a law (docs/derivation.md, "Implicit sliding mode"), they judge nothing."""

from __future__ import annotations

import math

import numpy as np

from ..spec.model import STEADY_WINDOW, TASK_MODES, Law, Mode, Spec
from ..synthesis.law import Design
from ..synthesis.psi import IMPLICIT, beta
from .result import Check

__all__ = ["chatter_checks", "reference_rate", "sigma_trace"]


def _law_text(loop) -> str:
    """The law in words: its type and discretization."""
    law = loop.law
    how = law.discretization
    layer = ", boundary layer" if law.boundary_layer else ""
    return f"{law.type.value} ({how}{layer})"


def _nonlinear(spec: Spec) -> list[tuple[str, object]]:
    loops = [("control", spec.control)] + ([("control.sync", spec.sync)] if spec.sync else [])
    return [(path, loop) for path, loop in loops if loop.law.type is not Law.LINEAR]


def reference_rate(spec: Spec, t: np.ndarray) -> np.ndarray:
    """dref at the times t, (m, n): 0 for a constant reference, the sine's derivative otherwise."""
    ref = spec.simulation.reference
    if ref.type == "constant":
        return np.zeros((len(t), spec.n))
    w = 2.0 * math.pi * ref.frequency
    phase = np.asarray(ref.phase or (0.0,) * spec.n, dtype=float)
    return np.asarray(ref.value, dtype=float) * w * np.cos(w * t[:, None] + phase)


def sigma_trace(d: Design, trace) -> np.ndarray | None:
    """The main loop's sigma = C G e + G de at the recorded samples (m, n), from the plant's true q and dq;
    None in the task modes (G depends on q there)."""
    spec = d.spec
    if spec.coupling.mode in TASK_MODES:
        return None
    de = trace.dq - reference_rate(spec, trace.t)
    C = np.asarray(spec.control.C, dtype=float)
    return (trace.e @ d.G.T) * C + de @ d.G.T


def _swing(d: Design, loop) -> np.ndarray | None:
    """Per axis, the torque step of every sign of the main loop's law flipping at once, 2 a |G^-1| U
    (sliding law, single-loop configuration modes; None otherwise)."""
    spec = d.spec
    if loop.law.type is not Law.SLIDING or spec.coupling.mode in TASK_MODES or \
            spec.coupling.mode is Mode.COUPLED_CONTROL:
        return None
    a = np.array([ax.inertia for ax in spec.axes])
    return 2.0 * a * (np.abs(d.G_inv) @ np.asarray(loop.law.gain, dtype=float))


def _torque_checks(d: Design, trace, last: np.ndarray, laws: str, interval: float) -> list[Check]:
    spec = d.spec
    tau = trace.tau[last]
    steps = np.mean(np.abs(np.diff(tau, axis=0)), axis=0) if len(tau) > 1 else None
    swing = _swing(d, spec.control)
    t0, t1 = float(trace.t[last][0]), float(trace.t[-1])
    out = []
    for k, ax in enumerate(spec.axes):
        unit = ax.effort_unit
        scale = (f"; a sign law switching at the sample rate moves it by up to 2 a |G^-1| U = {swing[k]:.3g} {unit}"
                 if swing is not None else "")
        value = float(steps[k]) if steps is not None and np.isfinite(steps[k]) else "none"
        out.append(Check(f"chatter.torque.{ax.name}", value, "info", True, "control.law",
                         f"{laws}: mean |tau[k+1] - tau[k]| between the recorded samples (every {interval:g} s) "
                         f"of the last second ({t0:.4g} to {t1:.4g} s), in {unit}{scale}"))
    return out


def _sigma_checks(d: Design, trace, last: np.ndarray) -> list[Check]:
    spec = d.spec
    sig = sigma_trace(d, trace)
    if sig is None:
        return []
    loop = spec.control
    b = beta(loop.C, spec.sample_time)
    implicit = loop.law.discretization == IMPLICIT
    out = []
    for i in range(spec.n):
        name = spec.axes[i].name if np.array_equal(d.G, np.eye(spec.n)) else f"e_z[{i}]"
        unit = f"{spec.axes[i].position_unit}/s"
        band = float(np.max(np.abs(sig[last, i]))) if np.any(last) else math.nan
        ref = ""
        if implicit:
            phi = loop.law.boundary_layer[i] if loop.law.boundary_layer else 0.0
            ref = (f"; the implicit law is linear within |sigma| <= phi + beta U = "
                   f"{phi + b[i] * loop.law.gain[i]:.3g} {unit} (beta = Ts (1 + C Ts / 2))"
                   + ("" if phi else ", and deadbeat there"))
        out.append(Check(f"chatter.sigma.{name}", band if math.isfinite(band) else "none", "info", True, "control.law",
                         f"max |sigma| over the last second's recorded samples, sigma = C e_z + de_z of the main loop "
                         f"from the plant's true q and dq (not the controller's estimates), in {unit}{ref}"))
    return out


def chatter_checks(d: Design, result) -> list[Check]:
    """Info checks for a spec with a sliding or finite-time law (none for linear laws): per axis the mean torque
    change between recorded samples over the last second, and per component of the main loop the largest |sigma|
    over it (configuration-space modes only: sigma is not in the trace, and in the task modes G depends on q)."""
    loops = _nonlinear(d.spec)
    if not loops:
        return []
    trace = result.trace
    last = trace.t >= trace.t[-1] - STEADY_WINDOW
    laws = "; ".join(f"{path}.law {_law_text(loop)}" for path, loop in loops)
    interval = float(np.median(np.diff(trace.t))) if len(trace.t) > 1 else d.spec.simulation.record_interval
    return _torque_checks(d, trace, last, laws, interval) + _sigma_checks(d, trace, last)
