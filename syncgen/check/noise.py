"""Encoder quantization noise through the linearized closed loop: the torque ripple it predicts in its
two regimes, and which gain drives it.

The model (docs/derivation.md, "Velocity estimators"): each axis's measured position is the true one
plus white uniform noise of one count's width, variance count^2 / 12. The count path's closed loop
(certify.py's state (q, w, y_prev, x)) linearized at rest is

    z' = A z + B n,    tau = C z + D n

and the torque's stationary variance is diag(C P C^T + D S D^T) with P = A P A^T + B S B^T (the
discrete Lyapunov equation, solved by doubling): the white-noise figure, right while the axes move
through counts irregularly. At standstill the rounding error is not white: the loop hunts between
two adjacent counts, a limit cycle at the frequency where the noise-to-torque gain peaks. The
hunting figure is that: the torque RMS of one encoder's error swinging by half a count (a sine of
amplitude count/2) at the frequency where |G_kj(e^(j w Ts))| is largest, max over w and j of
|G_kj| count_j / (2 sqrt 2). The simulated ripple lies between the two figures (on the rig: near
the white-noise one with a filtered difference, near the hunting one with the observer at rest);
the simulation's ripple is what verify judges, the figures say what drives it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..spec.gains import with_gains
from ..spec.model import Law, Spec
from ..synthesis.law import Design, design

DOUBLINGS_MAX = 64          # A^(2^64): any mode with |z| < 1 - 1e-15 has died out
SENSITIVITY_STEP = 0.8      # the factor each gain is scaled by to see which way the ripple moves
ELASTICITY_MIN = 0.1        # a gain that moves the ripple less than this (d ln ripple / d ln gain) is no driver
DRIVERS_SHOWN = 3           # a failing ripple check names this many drivers, strongest first


def noise_loop(d: Design, inertia_scale=None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of the count path's closed loop with the position noise n as input and tau as output."""
    spec = d.spec
    n, nx, ts = spec.n, d.n_states, spec.sample_time
    scale = np.ones(n) if inertia_scale is None else np.asarray(inertia_scale, dtype=float)
    a = np.array([ax.inertia for ax in spec.axes]) * scale
    q, w, y_prev, x, noise = (ca.SX.sym(s, k) for s, k in (("q", n), ("w", n), ("y_prev", n), ("x", nx), ("n", n)))
    q0 = np.array(d.operating_point or [0.0] * n, dtype=float)
    ref0 = np.array(d.h(q0)).ravel()
    y = q + noise
    tau, xn = d.step_counts(x, ca.DM.ones(nx), ca.DM.ones(n), y, y - y_prev, ca.DM(ref0), ca.DM.zeros(n))
    acc = tau / ca.DM(a)
    z = ca.vertcat(q, w, y_prev, x)
    z_next = ca.vertcat(q + ts * w + 0.5 * ts ** 2 * acc, w + ts * acc, y, xn)
    f = ca.Function("noise_loop", [z, noise], [ca.jacobian(z_next, z), ca.jacobian(z_next, noise),
                                                ca.jacobian(tau, z), ca.jacobian(tau, noise)])
    z0 = np.concatenate([q0, np.zeros(n), q0, np.zeros(nx)])
    return tuple(np.array(m) for m in f(z0, np.zeros(n)))


def stationary_covariance(A: np.ndarray, Q: np.ndarray) -> np.ndarray | None:
    """P = A P A^T + Q by doubling (P = sum A^k Q A^k^T); None if it does not converge (|z| >= 1)."""
    if np.max(np.abs(np.linalg.eigvals(A))) >= 1.0:
        return None
    P, Ak = Q.copy(), A.copy()
    for _ in range(DOUBLINGS_MAX):
        step = Ak @ P @ Ak.T
        P = P + step
        if not np.all(np.isfinite(P)):
            return None
        if np.max(np.abs(step)) <= 1e-15 * max(np.max(np.abs(P)), 1e-300):
            return P
        Ak = Ak @ Ak
    return None


def predicted_ripple(d: Design) -> np.ndarray | None:
    """Per axis, the RMS of the torque that white quantization noise (count^2/12 per axis) causes in the
    linearized loop around the simulated plant's inertia; None if the loop has no stationary variance."""
    sim_scale = d.spec.simulation.plant.inertia_scale
    A, B, C, D = noise_loop(d, sim_scale)
    S = np.diag([c * c / 12.0 for c in (d.spec.sensors.count(k) for k in range(d.spec.n))])
    P = stationary_covariance(A, B @ S @ B.T)
    if P is None:
        return None
    var = np.diag(C @ P @ C.T + D @ S @ D.T)
    return np.sqrt(np.maximum(var, 0.0))


FREQUENCIES = 160           # points of the log grid (1 Hz to Nyquist) the hunting figure is searched on


def hunting_ripple(d: Design) -> tuple[np.ndarray, np.ndarray] | None:
    """Per axis, the torque RMS of a one-count hunt (one encoder's error a sine of amplitude count/2 at
    the frequency where its gain to that torque peaks), and that frequency in Hz; None if the loop is
    not stable (no stationary ripple)."""
    spec = d.spec
    A, B, C, D = noise_loop(d, spec.simulation.plant.inertia_scale)
    if np.max(np.abs(np.linalg.eigvals(A))) >= 1.0:
        return None
    half = np.array([spec.sensors.count(k) / 2 for k in range(spec.n)])
    nyquist = 0.5 / spec.sample_time
    best, at = np.zeros(spec.n), np.zeros(spec.n)
    eye = np.eye(A.shape[0])
    for f in np.geomspace(1.0, 0.999 * nyquist, FREQUENCIES):
        z = np.exp(2j * np.pi * f * spec.sample_time)
        G = np.abs(C @ np.linalg.solve(z * eye - A, B) + D) * half        # torque amplitude per encoder
        peak = G.max(axis=1)
        better = peak > best
        best[better], at[better] = peak[better], f
    return best / np.sqrt(2.0), at


def gain_paths(spec: Spec) -> list[str]:
    """The gains that can drive the ripple: observer gains, the DOB's, C, K and the estimator's bandwidth."""
    paths = ["control.observer_gain", "control.C"]
    if spec.control.law.type is not Law.SLIDING:
        paths.append("control.law.K")
    if spec.sync is not None:
        paths += ["control.sync.observer_gain", "control.sync.C"]
        if spec.sync.law.type is not Law.SLIDING:
            paths.append("control.sync.law.K")
    if spec.dob_gain:
        paths.append("disturbance_observer.gain")
    return paths + ["sensors.estimator.bandwidth"]


@dataclass(frozen=True)
class Driver:
    path: str                  # the gain's spec key
    elasticity: float          # d ln(ripple) / d ln(gain) on the axis, from a 20% change
    ripple_if_lowered: float   # the predicted RMS with that gain x 0.8

    @property
    def advice(self) -> str:
        way = "lower" if self.elasticity > 0 else "raise"
        return (f"{self.path} drives it ({way} it: x{SENSITIVITY_STEP:g} gives a predicted RMS of "
                f"{self.ripple_if_lowered:.3g}, elasticity {self.elasticity:+.2f})")


def drivers(d: Design, base: np.ndarray) -> list[list[Driver]]:
    """Per axis, the gains ordered by how strongly they move its predicted ripple (strongest first)."""
    per_axis: list[list[Driver]] = [[] for _ in range(d.spec.n)]
    for path in gain_paths(d.spec):
        try:
            scaled = with_gains(d.spec, {path: SENSITIVITY_STEP})
            other = predicted_ripple(design(scaled, emit_c=False, check_domain=False))
        except Exception:          # the scaled design is invalid (a pll past its limit): not a driver
            continue
        if other is None:
            continue
        for k in range(d.spec.n):
            if base[k] > 0 and other[k] > 0:
                e = float(np.log(other[k] / base[k]) / np.log(SENSITIVITY_STEP))
                per_axis[k].append(Driver(path, e, float(other[k])))
    return [sorted(ds, key=lambda x: -abs(x.elasticity)) for ds in per_axis]
