"""The velocity estimators of the `sensors` section: from encoder counts to the q and dq the law uses.

Per axis and sample k the controller knows two positions, both in the axis's unit:
    y_k   the measured position (home + counts since homing x one count): absolute, may be large;
    dy_k  y_k - y_(k-1), from the counter's modular difference: exact and small.
Every estimator keeps its position state as a deviation from the last measurement (p = estimate -
y_(k-1)) and reads only dy, so its precision does not degrade with travel: y enters only the
output position q = y + deviation, which is all the law needs. Derived in docs/derivation.md:

  difference  v' = v + (1 - e^(-bw Ts)) (dy / Ts - v);            q = y,  dq = v'
  pll         e = dy - p;  w' = w + Ts ki e;  dq = w' + kp e;      q = y
              p' = Ts dq - e     (kp = 2 bw, ki = bw^2: a double pole at -bw in continuous time; the
              discrete poles are near, not at, e^(-bw Ts): within 2% at bw Ts = 0.057; Ts kp < 1)
  observer    the plant a q'' = u - d (a nominal inertia, d a constant disturbance) sampled under the
              held torque u_(k-1), predicted and corrected with the innovation nu = dy - (p + Ts w +
              Ts^2/(2a) (u - d)):  q = y + (M1 - 1) nu,  dq = w + Ts/a (u - d) + M2 nu,
              d' = d + M3 nu; M places the three poles of the error dynamics at e^(-bw Ts).
The observer's disturbance estimate d compensates the disturbance when the spec has no
disturbance_observer section (tauhat = d).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..spec.model import Spec

STATES_PER_AXIS = {"difference": 1, "pll": 2, "observer": 3}
STATE_NAMES = {"difference": ("v",), "pll": ("p", "w"), "observer": ("p", "w", "d")}


@dataclass(frozen=True)
class Estimator:
    kind: str
    n_states: int                  # estimator states (per-axis blocks of STATES_PER_AXIS, then u_prev)
    n_torque: int                  # observer: the applied torque of the last step, n; else 0
    compensates: bool              # its disturbance estimate is the law's tauhat
    # (x_est, y, dy) -> (q, dq, dist, x_est_next without u_prev); x_est includes u_prev for the observer
    function: ca.Function = field(repr=False)
    gains: dict = field(repr=False, default_factory=dict)


def observer_gain(a: float, ts: float, bw: float) -> np.ndarray:
    """M of the current-form observer of (q, w, d) for a q'' = u - d: the poles of (I - M H) A, the
    estimation error's dynamics, are all e^(-bw Ts) (Ackermann's formula on the pair (A, H A))."""
    A = np.array([[1.0, ts, -ts * ts / (2 * a)], [0.0, 1.0, -ts / a], [0.0, 0.0, 1.0]])
    HA = np.array([[1.0, 0.0, 0.0]]) @ A
    pole = math.exp(-bw * ts)
    coeff = np.poly([pole] * 3)                               # z^3 + c1 z^2 + c2 z + c3
    phi = sum(c * np.linalg.matrix_power(A, 3 - i) for i, c in enumerate(coeff))
    O = np.vstack([HA, HA @ A, HA @ A @ A])
    return phi @ np.linalg.solve(O, np.array([0.0, 0.0, 1.0]))


def pll_gains(bw: float) -> tuple[float, float]:
    """(kp, ki) of the critically damped tracking loop of bandwidth bw."""
    return 2.0 * bw, bw * bw


def _axis(kind: str, k: int, spec: Spec, xs: ca.SX, u, y, dy) -> tuple:
    """One axis: (q, dq, d, next states) of estimator `kind` from its states xs."""
    ts, bw = spec.sample_time, spec.sensors.bandwidth[k]
    if kind == "difference":
        alpha = -math.expm1(-bw * ts)
        v = xs[0] + alpha * (dy / ts - xs[0])
        return y, v, 0, [v]
    if kind == "pll":
        kp, ki = pll_gains(bw)
        e = dy - xs[0]
        w = xs[1] + ts * ki * e
        dq = w + kp * e
        return y, dq, 0, [ts * dq - e, w]
    a = spec.axes[k].inertia
    m = observer_gain(a, ts, bw)
    p, w, d = xs[0], xs[1], xs[2]
    acc = (u - d) * (1.0 / a)
    nu = dy - (p + ts * w + 0.5 * ts * ts * acc)
    dev = (m[0] - 1.0) * nu
    w_c = w + ts * acc + m[1] * nu
    d_c = d + m[2] * nu
    return y + dev, w_c, d_c, [dev, w_c, d_c]


def build(spec: Spec) -> Estimator:
    """The estimator the spec's sensors section declares, as a CasADi function."""
    kind, n = spec.sensors.estimator, spec.n
    m = STATES_PER_AXIS[kind]
    n_torque = n if kind == "observer" else 0
    x = ca.SX.sym("xe", n * m + n_torque)
    y, dy = ca.SX.sym("y", n), ca.SX.sym("dy", n)
    q, dq, dist, nxt = [], [], [], []
    for k in range(n):
        u = x[n * m + k] if n_torque else 0
        qk, dqk, dk, xk = _axis(kind, k, spec, x[k * m:(k + 1) * m], u, y[k], dy[k])
        q.append(qk)
        dq.append(dqk)
        dist.append(dk)
        nxt += xk
    f = ca.Function("estimate", [x, y, dy], [ca.vertcat(*q), ca.vertcat(*dq), ca.vertcat(*dist), ca.vertcat(*nxt)],
                    ["xe", "y", "dy"], ["q", "dq", "dist", "xe_next"])
    gains = {}
    if kind == "observer":
        gains = {"observer": [list(observer_gain(spec.axes[k].inertia, spec.sample_time, spec.sensors.bandwidth[k]))
                              for k in range(n)]}
    elif kind == "pll":
        gains = {"pll": [pll_gains(b) for b in spec.sensors.bandwidth]}
    return Estimator(kind, n * m + n_torque, n_torque, kind == "observer" and not spec.dob_gain, f, gains)


def layout(est: Estimator, n: int) -> list[tuple[str, int, str]]:
    """The estimator's state blocks (name, size, what), laid out after the law's."""
    names = ", ".join(STATE_NAMES[est.kind])
    blocks = [("estimator", n * STATES_PER_AXIS[est.kind],
               f"velocity estimator ({est.kind}) states per axis ({names}), position as a deviation from the last "
               "measured position")]
    if est.n_torque:
        blocks.append(("torque", est.n_torque, "the torque applied at the last step, the observer's next prediction's input"))
    return blocks


def count_path(est: Estimator, law: ca.Function, n_law: int, n: int) -> ca.Function:
    """step_counts (x, started, en, y, dy, ref, dref) -> (tau, x_next): the estimator, then `law` (the design's
    law function) fed its q, dq (and disturbance estimate); the observer keeps the applied torque for its next
    prediction."""
    x, started = ca.SX.sym("x", n_law + est.n_states), ca.SX.sym("started", n_law + est.n_states)
    en, y, dy, ref, dref = (ca.SX.sym(s, n) for s in ("en", "y", "dy", "ref", "dref"))
    q, dq, dist, xe_next = est.function(x[n_law:], y, dy)
    outs = law(x[:n_law], started[:n_law], en, q, dq, ref, dref, *([dist] if est.compensates else []))
    tau = outs[0]
    x_next = ca.vertcat(outs[1], xe_next, *([tau] if est.n_torque else []))
    return ca.Function("step_counts", [x, started, en, y, dy, ref, dref], [tau, x_next],
                       ["x", "started", "en", "y", "dy", "ref", "dref"], ["tau", "x_next"])
