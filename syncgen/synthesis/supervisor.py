"""The supervisor of the `supervision` section: the limits the generated step watches, its latched faults
and the safe output (docs/derivation.md, "Supervision").

Per sample, after the law has computed its torque tau, with e = h(q) - ref the control error of the
*measured* position (q itself outside the task modes; with sensors, the encoders' count: no estimator lag
between a fault and its trip), w the velocity the law used (measured, or estimated from the counts) and
m the counts each encoder moved since the last step:

    following_k = |e_k| > following_error_k                 one per axis
    encoder_k   = |m_k| > count_jump_k                      one per axis (sensors)
    sync        = max_k e_k - min_k e_k > sync_error
    spread      = max_k tau_k / L_k - min_k tau_k / L_k     the torque one axis spends against the others
    timer'      = timer + Ts if spread > fraction else 0
    effort      = timer' >= time                            a warning, not a fault
    flags'      = max(flags, trips)                         latched until <name>_clear_fault
    active      = any fault flag of flags'
    safe_k      = -sat(a_k r w_k)  (brake)  or  0  (zero_torque)
    tau_out     = safe if active else tau

The flags are reals (0 or 1) laid out as FLAGS below; the C wrapper turns them into the documented bit
mask. Every decision is a comparison: with no flag set and no limit crossed tau_out is tau exactly, so
the stability certificate (which linearizes the law) covers the loop while no fault is active, and the
supervisor's states (the flags and the timer) are constants there (their Jacobian is zero).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..spec.model import Spec

# the bits of <name>_fault_flags, by kind (the per-axis flags of a kind are OR-ed into its bit)
BITS = {"following_error": 0x1, "sync_error": 0x2, "encoder": 0x4, "sync_effort": 0x8}
FAULT_KINDS = ("following_error", "sync_error", "encoder")       # sync_effort is a warning
NAMES = ("q", "ref", "tau", "w", "moved", "flags", "timer")
OUT_NAMES = ("tau_out", "safe", "flags_next", "timer_next", "active")


def layout(n: int) -> list[tuple[str, int]]:
    """The flags array: (kind, axis) per element; axis -1 for the machine-wide ones."""
    return ([("following_error", k) for k in range(n)] + [("encoder", k) for k in range(n)]
            + [("sync_error", -1), ("sync_effort", -1)])


@dataclass(frozen=True)
class Supervisor:
    n_flags: int
    kinds: tuple[str, ...]                        # the kind of each flag (a key of BITS)
    function: ca.Function = field(repr=False)     # (q, ref, tau, w, moved, flags, timer) -> OUT_NAMES
    action: str
    brake_gain: tuple[float, ...]                 # a_k * brake_rate, per axis (0 for zero_torque)


def _spread(tau: ca.SX, limits: list[float]) -> ca.SX:
    """max_k tau_k / L_k - min_k tau_k / L_k."""
    u = [tau[k] / limits[k] for k in range(len(limits))]
    hi, lo = u[0], u[0]
    for v in u[1:]:
        hi, lo = ca.fmax(hi, v), ca.fmin(lo, v)
    return hi - lo


def build(spec: Spec, h: ca.Function) -> Supervisor:
    """The supervisor's CasADi function for the spec's `supervision` section; h is the design's q -> h(q)."""
    sup = spec.supervision
    n, ts = spec.n, spec.sample_time
    q, ref, tau, w, moved = (ca.SX.sym(s, n) for s in ("q", "ref", "tau", "w", "moved"))
    e = h(q) - ref
    lay = layout(n)
    flags, timer = ca.SX.sym("flags", len(lay)), ca.SX.sym("timer", 1)
    zero = ca.SX(0)
    trips = []
    for kind, k in lay:
        if kind == "following_error" and sup.following_error is not None:
            trips.append(ca.fabs(e[k]) > sup.following_error[k])
        elif kind == "encoder" and sup.count_jump is not None:
            trips.append(ca.fabs(moved[k]) > sup.count_jump[k])
        elif kind == "sync_error" and sup.sync_error is not None:
            trips.append(ca.mmax(e) - ca.mmin(e) > sup.sync_error)
        else:
            trips.append(zero)
    timer_next = timer
    if sup.sync_effort is not None:
        spread = _spread(tau, [ax.torque_limit for ax in spec.axes])
        timer_next = ca.if_else(spread > sup.sync_effort.fraction, timer + ts, 0.0)
        trips[-1] = timer_next >= sup.sync_effort.time
    flags_next = ca.vertcat(*[ca.fmax(flags[i], t) for i, t in enumerate(trips)])
    faults = [flags_next[i] for i, (kind, _) in enumerate(lay) if kind in FAULT_KINDS]
    active = faults[0]
    for f in faults[1:]:
        active = ca.fmax(active, f)
    gain = [ax.inertia * sup.brake_rate if sup.action == "brake" else 0.0 for ax in spec.axes]
    safe = []
    for k, ax in enumerate(spec.axes):
        if sup.action != "brake":
            safe.append(ca.SX(0))
            continue
        b = -gain[k] * w[k]
        lim = ax.torque_limit
        safe.append(b if lim is None else ca.fmin(ca.fmax(b, -lim), lim))
    safe = ca.vertcat(*safe)
    tau_out = ca.if_else(active, safe, tau)
    f = ca.Function("supervise", [q, ref, tau, w, moved, flags, timer],
                    [tau_out, safe, flags_next, timer_next, active], list(NAMES), list(OUT_NAMES))
    return Supervisor(len(lay), tuple(kind for kind, _ in lay), f, sup.action, tuple(float(g) for g in gain))


def compose(spec: Spec, law: ca.Function, sup: Supervisor, est, n_law: int) -> ca.Function:
    """The step (the count path with sensors) and the supervisor composed, as the C composes them: the
    supervisor sees the measured position, the law's torque and the velocity it used; while a fault is active the
    law's states stay put and the safe torque is applied (and, with sensors, fed to the estimator)."""
    n = spec.n
    nx = n_law + (est.n_states if est else 0)
    x, started = ca.SX.sym("x", nx), ca.SX.sym("started", nx)
    en, a, b, ref, dref, moved = (ca.SX.sym(s, n) for s in ("en", "a", "b", "ref", "dref", "moved"))
    flags, timer = ca.SX.sym("flags", sup.n_flags), ca.SX.sym("timer", 1)
    if est is None:                       # a, b = q, dq
        q, dq, extra, xe_next = a, b, ([ca.DM.zeros(n)] if law.n_in() > 7 else []), None
    else:                                 # a, b = y, dy
        q, dq, dist, xe_next = est.function(x[n_law:], a, b)
        extra = [dist] if est.compensates else []
    outs = law(x[:n_law], started[:n_law], en, q, dq, ref, dref, *extra)
    # the supervisor watches the measured position (a = q, or the encoders' y), not the estimate
    tau_out, _, flags_next, timer_next, active = sup.function(a, ref, outs[0], dq, moved, flags, timer)
    x_law = ca.if_else(active, x[:n_law], outs[1])
    parts = [x_law] if est is None else [x_law, xe_next, *([tau_out] if est.n_torque else [])]
    names = ["x", "started", "en"] + (["q", "dq"] if est is None else ["y", "dy"]) + ["ref", "dref"]
    return ca.Function("supervised", [x, started, en, a, b, ref, dref, flags, timer, moved],
                       [tau_out, ca.vertcat(*parts), flags_next, timer_next],
                       names + ["flags", "timer", "moved"], ["tau", "x_next", "flags_next", "timer_next"])


def mask(flags: np.ndarray, n: int, axis: int | None = None) -> int:
    """The bit mask of a flags array (only the given axis's per-axis flags, and no machine-wide ones, when
    `axis` is given): what <name>_fault_flags and <name>_fault_axis return."""
    bits = 0
    for (kind, k), v in zip(layout(n), np.asarray(flags, dtype=float).ravel()):
        if v != 0 and (axis is None or k == axis):
            bits |= BITS[kind]
    return bits
