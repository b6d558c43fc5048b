"""The closed forms behind `syncgen tune` (docs/derivation.md, "Tuning from a requirement"): the double pole's
settling time and bandwidth, which coordinates are differences, the gains of a pole and a ratio pair, the
torque the reference's step needs, and each axis's predicted settling time. No search here (tune.py)."""

from __future__ import annotations

import math

import numpy as np

from ..spec.model import SETTLING_BAND, Mode, Spec
from ..synthesis.law import Design

SETTLING_POINTS = 200001             # the grid axis_settling searches the band's last exit on
SETTLING_FACTOR = 5.8339             # (1 + x) e^-x = 0.02 at x = 5.8339: the double pole's 2% settling time x / p
BANDWIDTH_FACTOR = math.sqrt(math.sqrt(2.0) - 1.0)   # |p^2 / (j w + p)^2| = 1/sqrt 2 at w = 0.6436 p
DIFFERENCE_TOL = 1e-9                 # a row of T whose sum is this small (relative) is a difference coordinate


def pole(bandwidth_hz: float | None = None, settling_time: float | None = None) -> float:
    """p of the double pole for a -3 dB bandwidth (Hz) or a 2% settling time (s)."""
    if settling_time is not None:
        return SETTLING_FACTOR / settling_time
    return 2.0 * math.pi * bandwidth_hz / BANDWIDTH_FACTOR


def settling_of(p: float) -> float:
    return SETTLING_FACTOR / p


def bandwidth_of(p: float) -> float:
    return BANDWIDTH_FACTOR * p / (2.0 * math.pi)


def difference_rows(T: np.ndarray) -> np.ndarray:
    """Which rows of T are difference coordinates (sum to zero: blind to the common motion)."""
    return np.abs(T.sum(axis=1)) <= DIFFERENCE_TOL * np.abs(T).sum(axis=1)


def gain_values(spec: Spec, d0: Design, p: float, p_sync: float | None, ratio_l: float, ratio_e: float) -> dict:
    """The spec paths tune sets and their values."""
    n = spec.n
    poles = np.full(n, p)
    values = {}
    if spec.coupling.mode is Mode.COUPLED_CONTROL:     # the sync loop at p_sync, or with the tracking loop
        ps = p if p_sync is None else p_sync
        for key, v in (("C", ps), ("law.K", ps), ("observer_gain", ratio_l * max(p, ps))):
            values[f"control.sync.{key}"] = v
    elif p_sync is not None:
        poles = np.where(difference_rows(d0.T), p_sync, p)
    values["control.C"] = [float(v) for v in poles]
    values["control.law.K"] = [float(v) for v in poles]
    fastest = max(p, p_sync or 0.0)
    values["control.observer_gain"] = ratio_l * fastest
    if spec.dob_gain is not None:
        values["disturbance_observer.gain"] = ratio_e * fastest
    if spec.sensors is not None:
        values["sensors.estimator.bandwidth"] = ratio_e * fastest
    return values


def peak_torque(spec: Spec, d: Design, p: float, p_sync: float | None) -> np.ndarray:
    """The torque the reference asks for at the first sample of the run, per axis (nan in the task modes,
    where it goes through J and is left to verify's saturation check)."""
    n, sim = spec.n, spec.simulation
    if d.is_task:
        return np.full(n, np.nan)
    a = np.array([ax.inertia for ax in spec.axes]) * np.asarray(sim.plant.inertia_scale, dtype=float)
    ref = sim.reference
    q0 = np.asarray(sim.initial_position or [0.0] * n, dtype=float)
    if ref.type == "constant":
        step, extra = np.asarray(ref.value, dtype=float) - q0, np.zeros(n)
    else:
        offset = np.asarray(ref.offset or [0.0] * n, dtype=float)
        phase = np.asarray(ref.phase or [0.0] * n, dtype=float)
        amplitude = np.asarray(ref.value, dtype=float)
        step = offset + amplitude * np.sin(phase) - q0
        extra = a * np.abs(amplitude) * (2 * math.pi * ref.frequency) ** 2
    if spec.coupling.mode is Mode.COUPLED_CONTROL:      # both loops answer the step: u = f_q + lambda T^-1 f_s
        accel = (p ** 2 + spec.coupling.lam * (p_sync or p) ** 2) * step
    elif p_sync is None:
        accel = p ** 2 * step
    else:
        rates = np.where(difference_rows(d.T), p_sync, p) ** 2
        accel = np.linalg.solve(d.T, rates * (d.T @ step))
    return a * np.abs(accel) + extra + np.abs(np.asarray(sim.plant.load, dtype=float))


def axis_settling(spec: Spec, d: Design, p: float, p_sync: float | None) -> np.ndarray | None:
    """Each axis's predicted 2% settling time for the spec's step (None: a sine reference or a task mode).
    Every coordinate i of T e decays as (1 + p_i t) e^(-p_i t), so e_k(t) = sum_i (T^-1)_ki (T e(0))_i
    s(p_i t); an axis that mixes a slow and a fast coordinate leaves its band later than either pole's
    5.8339 / p_i when the slow one's share of e_k(0) is large. Found on a grid of SETTLING_POINTS to 40 / p."""
    sim = spec.simulation
    if d.is_task or sim.reference.type != "constant":
        return None
    n = spec.n
    e0 = np.asarray(sim.initial_position or [0.0] * n, dtype=float) - np.asarray(sim.reference.value, dtype=float)
    if p_sync is None or spec.coupling.mode is Mode.COUPLED_CONTROL or d.T is None:
        T, rates = np.eye(n), np.full(n, p)
    else:
        T, rates = np.asarray(d.T, dtype=float), np.where(difference_rows(d.T), p_sync, p)
    t = np.linspace(0.0, 40.0 / rates.min(), SETTLING_POINTS)
    x = rates[None, :] * t[:, None]
    shape = (1.0 + x) * np.exp(-x)                                   # (m, n): each coordinate's decay
    e = (shape * (T @ e0)[None, :]) @ np.linalg.inv(T).T             # (m, n): each axis's error
    out = np.zeros(n)
    for k in range(n):
        if e0[k] != 0:
            outside = np.nonzero(np.abs(e[:, k]) > SETTLING_BAND * abs(e0[k]))[0]
            out[k] = t[outside[-1] + 1] if len(outside) and outside[-1] + 1 < len(t) else 0.0
    return out
