"""Discrete-time stability certificate of a design, built from its CasADi step function.

The closed loop is the generated step (every state started, every loop enabled, no saturation
active) at rest at the operating point (q = 0; task modes: the simulation's initial position, or
the domain's centre) around the sampled plant `a_k s_k q_k'' = tau_k` under a held torque, integrated exactly:

    q[k+1] = q + Ts w + Ts^2 / (2 a s) tau,    w[k+1] = w + Ts / (a s) tau

with s the inertia scale (1: the nominal plant), or around the compliant plant of twomass.py (the two-mass drives
sampled exactly, the controller handed the encoder's side). Its Jacobian at the origin is the state matrix
of the linear closed loop when Psi is linear; for the sliding and finite-time laws it is the
linear part inside the boundary layer (or, without one, the loop with Psi's discontinuous part
removed), and it says nothing about saturation, friction or the reaching phase.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..synthesis.law import Design, design
from ..spec.model import Spec
from .twomass import SampledPlant

NEUTRAL_TOL = 1e-9          # |z| within this of 1 is a neutral (undamped) mode


@dataclass(frozen=True)
class Mode:
    z: complex
    magnitude: float
    time_constant: float | None     # s, -Ts / ln|z| (None for |z| >= 1)
    states: tuple[str, ...]         # the state blocks that carry most of the mode


@dataclass(frozen=True)
class Certificate:
    spectral_radius: float
    modes: tuple[Mode, ...]             # every eigenvalue, largest |z| first
    unstable: tuple[Mode, ...]          # |z| > 1 + tol
    neutral: tuple[Mode, ...]           # | |z| - 1 | <= tol
    n_states: int

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0 - NEUTRAL_TOL


def state_labels(d: Design, plant=None) -> list[str]:
    labels = list(plant.labels) if isinstance(plant, SampledPlant) else ["plant.q"] * d.spec.n + ["plant.w"] * d.spec.n
    if d.step_counts is not None:
        labels += ["sensor.last_position"] * d.spec.n
    for b in d.blocks:
        labels += [f"observer.{b.name}" if b.name not in ("estimator", "torque") else f"estimator.{b.name}"] * b.size
    return labels


def plant_model(d: Design, plant=None):
    """(z, q, w, advance, z0) of the sampled plant: its state z (SX), the measured positions and velocities (SX in
    z), advance(tau) = z[k+1] under the held torque, the state at rest at the operating point. `plant`: None (the
    nominal inertia), an inertia scale per axis (the rigid plant a s q'' = tau) or a twomass.SampledPlant."""
    n, ts = d.spec.n, d.spec.sample_time
    q0 = np.array(d.operating_point or [0.0] * n, dtype=float)
    if isinstance(plant, SampledPlant):
        z = ca.SX.sym("z", plant.A.shape[0])
        return (z, ca.mtimes(ca.DM(plant.Cq), z), ca.mtimes(ca.DM(plant.Cw), z),
                lambda tau: ca.mtimes(ca.DM(plant.A), z) + ca.mtimes(ca.DM(plant.B), tau), plant.P @ q0)
    scale = np.ones(n) if plant is None else np.asarray(plant, dtype=float)
    a = np.array([ax.inertia for ax in d.spec.axes]) * scale
    q, w = ca.SX.sym("q", n), ca.SX.sym("w", n)

    def advance(tau):
        acc = tau / ca.DM(a)
        return ca.vertcat(q + ts * w + 0.5 * ts ** 2 * acc, w + ts * acc)
    return ca.vertcat(q, w), q, w, advance, np.concatenate([q0, np.zeros(n)])


def controller(d: Design, q, w):
    """(tau, x, x_next, sensor, sensor_next, sensor0) of the generated step at rest on the reference, handed the
    measured q and w (SX): with sensors the count path, its estimator fed y = q and dy = q - y_prev
    (quantization left out), y_prev a state of its own."""
    n, nx = d.spec.n, d.n_states
    x = ca.SX.sym("x", nx)
    # the equilibrium: at rest at the operating point, on the reference (task modes: h_ref = h(q0))
    q0 = np.array(d.operating_point or [0.0] * n, dtype=float)
    ref0 = ca.DM(np.array(d.h(q0)).ravel())
    if d.step_counts is None:
        tau, xn = d.step(x, ca.DM.ones(nx), ca.DM.ones(n), q, w, ref0, ca.DM.zeros(n))
        return tau, x, xn, [], [], []
    y_prev = ca.SX.sym("y_prev", n)
    tau, xn = d.step_counts(x, ca.DM.ones(nx), ca.DM.ones(n), q, q - y_prev, ref0, ca.DM.zeros(n))
    return tau, x, xn, [y_prev], [q], [q0]


def closed_loop_matrix(d: Design, inertia_scale=None) -> np.ndarray:
    """The linearized closed-loop state matrix, state (plant, x) with the plant's state (q, w) (plant_model);
    with sensors (plant, y_prev, x)."""
    z, q, w, advance, z0 = plant_model(d, inertia_scale)
    tau, x, xn, sensor, sensor_next, sensor0 = controller(d, q, w)
    nxt = ca.vertcat(advance(tau), *sensor_next, xn)
    state = ca.vertcat(z, *sensor, x)
    jac = ca.Function("closed_loop", [state], [ca.jacobian(nxt, state)])
    return np.array(jac(np.concatenate([z0, *sensor0, np.zeros(d.n_states)])))


def certify(d: Design, inertia_scale=None) -> Certificate:
    """`inertia_scale`: the plant (plant_model): None, an inertia scale, or a twomass.SampledPlant."""
    A = closed_loop_matrix(d, inertia_scale)
    vals, vecs = np.linalg.eig(A)
    try:
        left = np.linalg.inv(vecs)
    except np.linalg.LinAlgError:        # defective matrix: fall back to the right eigenvectors
        left = vecs.conj().T
    labels = state_labels(d, inertia_scale)
    order = np.argsort(-np.abs(vals), kind="stable")
    modes = []
    ts = d.spec.sample_time
    for i in order:
        z = complex(vals[i])
        mag = abs(z)
        # participation factors |w_i,j v_j,i|: which states carry the mode, whatever their units
        part = np.abs(left[i, :] * vecs[:, i])
        share: dict[str, float] = {}
        for j, label in enumerate(labels):
            share[label] = share.get(label, 0.0) + float(part[j])
        total = sum(share.values()) or 1.0
        carried = tuple(sorted(k for k, v in share.items() if v / total > 0.2))
        tc = -ts / math.log(mag) if 0 < mag < 1 else None
        modes.append(Mode(z, mag, tc, carried))
    rho = modes[0].magnitude if modes else 0.0
    unstable = tuple(m for m in modes if m.magnitude > 1 + NEUTRAL_TOL)
    neutral = tuple(m for m in modes if abs(m.magnitude - 1) <= NEUTRAL_TOL)
    return Certificate(rho, tuple(modes), unstable, neutral, A.shape[0])


def _stable_with(spec: Spec, **changes) -> bool:
    try:
        return certify(design(dataclasses.replace(spec, **changes), emit_c=False, check_domain=False)).stable
    except Exception:      # a change that makes the design invalid counts as unstable
        return False


def largest_stable_factor(stable, start: float = 1.0, limit: float = 1e4, rel: float = 0.01) -> float | None:
    """The largest factor f >= start with stable(f), by doubling then bisection on a log scale.
    None if stable(start) is false; `limit` if still stable there."""
    if not stable(start):
        return None
    lo, hi = start, start * 2
    while stable(hi):
        lo, hi = hi, hi * 2
        if hi > limit:
            return limit
    while hi / lo > 1 + rel:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def stability_limits(spec: Spec) -> dict:
    """Largest stable sample time and observer-gain scale factors (every other setting fixed)."""
    out = {"sample_time": None, "observer_gain_scale": None, "dob_gain_scale": None}
    f = largest_stable_factor(lambda s: _stable_with(spec, sample_time=spec.sample_time * s))
    out["sample_time"] = None if f is None else spec.sample_time * f

    def scaled_loop(loop, s):
        return dataclasses.replace(loop, observer_gain=tuple(v * s for v in loop.observer_gain))

    def observers(s):
        return _stable_with(spec, control=scaled_loop(spec.control, s),
                            sync=scaled_loop(spec.sync, s) if spec.sync else None)
    out["observer_gain_scale"] = largest_stable_factor(observers)
    if spec.dob_gain:
        out["dob_gain_scale"] = largest_stable_factor(
            lambda s: _stable_with(spec, dob_gain=tuple(v * s for v in spec.dob_gain)))
    return out
