"""Encoder quantization noise through the linearized closed loop: the torque ripple it predicts, in the
regime the spec's reference puts the axes in at steady state, and which gain drives it.

Two regimes (docs/derivation.md, "The quantization-noise model"):

- **moving** (a sine reference): the rounding error of each encoder is white, uniform, variance
  count^2 / 12. The count path's closed loop (certify.py's state (q, w, y_prev, x), the simulated
  plant linearized along the motion: inertia, viscous friction, the coupling springs) is
  z' = A z + B n, tau = C z + D n, and the torque's stationary variance is diag(C P C^T + D S D^T)
  with P = A P A^T + B S B^T (the discrete Lyapunov equation, solved by doubling).
- **standstill** (a constant reference): the rounding error is not noise; integral action parks the
  axis on a count boundary and the quantizer acts as a relay of +-count/2 around it. Opening the loop
  at encoder j (the plant linearized at rest, where the Coulomb friction's tanh has its slope), the
  relay's describing function 2 c / (pi a) balances the transfer H(z) from the measured position to
  the true one where H is real and positive: a limit cycle there, of amplitude a = (2 c / pi) |H|,
  valid while a <= c/2 (the position stays between the two counts). Integral action makes the measured
  mean equal the rest position, which sets the wave's duty (the share of time on the upper count): a
  rest position on a count gives no hunt at all. The torque is that pulse wave's harmonics through the
  transfer to each torque, summed over the hunting encoders as independent.

The simulation's ripple is what verify judges; the prediction says how much of it the encoders'
resolution accounts for, and (by the elasticity of the prediction to each gain) what drives it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..emit.codegen import COULOMB_WIDTH
from ..spec.gains import with_gains
from ..spec.model import Law, Spec
from ..synthesis.law import Design, design

DOUBLINGS_MAX = 64          # A^(2^64): any mode with |z| < 1 - 1e-15 has died out
SENSITIVITY_STEP = 0.8      # the factor each gain is scaled by to see which way the ripple moves
ELASTICITY_MIN = 0.1        # a gain that moves the ripple less than this (d ln ripple / d ln gain) is no driver
DRIVERS_SHOWN = 3           # a failing ripple check names this many drivers, strongest first
FREQUENCIES = 2000          # points of the log grid (1 Hz to Nyquist) the relay's balance is searched on
HARMONICS = 99              # the square wave's odd harmonics up to this one (and below Nyquist) count
TAYLOR_TERMS = 20           # of exp(M) after scaling |M| below 1/2: error far below double precision


def at_rest(spec: Spec) -> bool:
    """Whether the axes are at rest over the ripple window (the simulation's last second)."""
    ref = spec.simulation.reference
    return ref.type == "constant" or ref.frequency == 0 or not any(ref.value)


def _expm(M: np.ndarray) -> np.ndarray:
    """exp(M) by scaling and squaring (the matrices are small: the plant's 2n states and n inputs)."""
    norm = np.linalg.norm(M, 1)
    s = max(0, int(np.ceil(np.log2(norm))) + 1) if norm > 0 else 0
    X, E, T = M / 2.0 ** s, np.eye(len(M)), np.eye(len(M))
    with np.errstate(all="ignore"):        # a plant too stiff for double: non-finite, refused by _stable
        for k in range(1, TAYLOR_TERMS):
            T = T @ X / k
            E = E + T
        for _ in range(s):
            E = E @ E
    return E


def plant_zoh(spec: Spec, resting: bool) -> tuple[np.ndarray, np.ndarray]:
    """(Ad, Bd) of the simulated plant, linearized and sampled with a zero-order hold: state (q, w),
    input tau. Inertia x inertia_scale, viscous friction, the springs between neighbours, and at rest the
    slope of the Coulomb friction c tanh(w / COULOMB_WIDTH) (moving, it is flat)."""
    n, ts, p = spec.n, spec.sample_time, spec.simulation.plant
    a = np.array([ax.inertia for ax in spec.axes]) * np.asarray(p.inertia_scale or [1.0] * n, dtype=float)
    b = np.asarray(p.viscous, dtype=float) + (np.asarray(p.coulomb, dtype=float) / COULOMB_WIDTH if resting else 0.0)
    springs = np.zeros((n, n))
    for k in range(n - 1):
        springs[np.ix_([k, k + 1], [k, k + 1])] += p.coupling_stiffness * np.array([[1.0, -1.0], [-1.0, 1.0]])
    M = np.zeros((3 * n, 3 * n))
    M[:n, n:2 * n] = np.eye(n) * ts
    M[n:2 * n, :n] = -springs / a[:, None] * ts
    M[n:2 * n, n:2 * n] = -np.diag(b / a) * ts
    M[n:2 * n, 2 * n:] = np.diag(1.0 / a) * ts
    E = _expm(M)
    return E[:2 * n, :2 * n], E[:2 * n, 2 * n:]


def quantization_loop(d: Design, resting: bool, opened: int | None = None):
    """(A, B, C, D) of the count path's closed loop around the simulated plant, input v (one per encoder),
    outputs (tau, q). With opened=None, v is each encoder's rounding error (y = q + v); with opened=j,
    encoder j measures v_j instead of q_j (the loop broken there) and the others are exact."""
    spec = d.spec
    n, nx = spec.n, d.n_states
    Ad, Bd = plant_zoh(spec, resting)
    q, w, y_prev, x, v = (ca.SX.sym(s, k) for s, k in (("q", n), ("w", n), ("y_prev", n), ("x", nx), ("v", n)))
    q0 = np.array(d.operating_point or [0.0] * n, dtype=float)
    ref0 = np.array(d.h(q0)).ravel()
    if opened is None:
        y = q + v
    else:
        closed = np.ones(n)
        closed[opened] = 0.0
        y = q * ca.DM(closed) + v * ca.DM(1.0 - closed)
    tau, xn = d.step_counts(x, ca.DM.ones(nx), ca.DM.ones(n), y, y - y_prev, ca.DM(ref0), ca.DM.zeros(n))
    z = ca.vertcat(q, w, y_prev, x)
    z_next = ca.vertcat(ca.mtimes(ca.DM(Ad), ca.vertcat(q, w)) + ca.mtimes(ca.DM(Bd), tau), y, xn)
    out = ca.vertcat(tau, q)
    f = ca.Function("quantization_loop", [z, v], [ca.jacobian(z_next, z), ca.jacobian(z_next, v),
                                                  ca.jacobian(out, z), ca.jacobian(out, v)])
    z0 = np.concatenate([q0, np.zeros(n), q0, np.zeros(nx)])
    return tuple(np.array(m) for m in f(z0, np.zeros(n)))


def _stable(A: np.ndarray) -> bool:
    """Every eigenvalue inside the unit circle (a plant too stiff for double gives a non-finite A: not)."""
    return bool(np.all(np.isfinite(A))) and float(np.max(np.abs(np.linalg.eigvals(A)))) < 1.0


def stationary_covariance(A: np.ndarray, Q: np.ndarray) -> np.ndarray | None:
    """P = A P A^T + Q by doubling (P = sum A^k Q A^k^T); None if it does not converge (|z| >= 1)."""
    if not _stable(A):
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


def white_ripple(d: Design, resting: bool = False) -> np.ndarray | None:
    """Per axis, the torque RMS that white quantization noise (count^2/12 per encoder) causes in the
    linearized loop; None if the loop has no stationary variance."""
    n = d.spec.n
    A, B, C, D = quantization_loop(d, resting)
    C, D = C[:n], D[:n]
    S = np.diag([c * c / 12.0 for c in (d.spec.sensors.count(k) for k in range(n))])
    P = stationary_covariance(A, B @ S @ B.T)
    if P is None:
        return None
    return np.sqrt(np.maximum(np.diag(C @ P @ C.T + D @ S @ D.T), 0.0))


@dataclass(frozen=True)
class Hunt:
    """The relay limit cycle of one encoder at standstill."""
    encoder: int               # the axis whose encoder hunts between two counts
    duty: float                # the share of time on the upper count
    frequency: float           # Hz
    amplitude: float           # of the true position's swing, in counts (<= 1/2)
    torque_rms: np.ndarray     # per axis, of the square wave's odd harmonics through the loop


NEWTON_STEPS = 50          # to find the rest position h(q) = reference (one step in the joint modes)


def rest_position(d: Design) -> np.ndarray | None:
    """Where the axes come to rest under the constant reference: the q with h(q) = reference (h is the
    identity outside the task modes), by Newton's method from the linearization point; None if it does
    not converge."""
    n = d.spec.n
    ref = np.array(d.spec.simulation.reference.value, dtype=float)
    q = ca.SX.sym("q", n)
    newton = ca.Function("newton", [q], [d.h(q), ca.jacobian(d.h(q), q)])
    x = np.array(d.operating_point or [0.0] * n, dtype=float)
    for _ in range(NEWTON_STEPS):
        h, J = (np.array(m) for m in newton(x))
        r = h.ravel() - ref
        if np.max(np.abs(r)) <= 1e-12 * max(1.0, np.max(np.abs(ref))):
            return x
        try:
            x = x - np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            return None
    return None


def duty(spec: Spec, rest: np.ndarray | None) -> np.ndarray:
    """Per encoder, the share of time a hunt spends on the upper of the two counts the rest position lies
    between (integral action makes the measured mean equal it): 0 on a count (no hunt), 1/2 midway; 1/2
    (the largest ripple) where the rest position is not known."""
    if rest is None:
        return np.full(spec.n, 0.5)
    out = np.empty(spec.n)
    for k in range(spec.n):
        u = rest[k] * spec.sensors.counts_per_unit[k]
        frac = u - np.floor(u)
        out[k] = 0.0 if min(frac, 1.0 - frac) <= 1e-9 * max(1.0, abs(u)) else frac
    return out


def _response(A, B, C, D, f: float, ts: float) -> np.ndarray:
    z = np.exp(2j * np.pi * f * ts)
    return C @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B) + D


def hunts(d: Design) -> list[Hunt] | None:
    """The encoders' relay limit cycles at standstill (an encoder without one rests on a count); None if
    the loop is not stable."""
    spec = d.spec
    n, ts = spec.n, spec.sample_time
    nyquist = 0.5 / ts
    grid = np.geomspace(1.0, 0.999 * nyquist, FREQUENCIES)
    shares = duty(spec, rest_position(d))
    if not _stable(quantization_loop(d, True)[0]):
        return None
    found = []
    for j in range(n):
        wave = np.sin(np.pi * shares[j])       # the relay's fundamental, relative to a symmetric square wave
        if wave == 0.0:
            continue                           # at rest on a count: the measured error is zero, no hunt
        A, B, C, D = quantization_loop(d, True, opened=j)      # not stable itself: its integrators are open
        b, dj = B[:, j:j + 1], D[:, j:j + 1]
        h = np.array([_response(A, b, C, dj, f, ts)[:, 0] for f in grid])     # (tau..., q...) per frequency
        hq = h[:, n + j]
        count = spec.sensors.count(j)
        best = None
        for i in range(len(grid) - 1):
            if hq[i].imag * hq[i + 1].imag > 0 or hq[i].real <= 0 or hq[i + 1].real <= 0:
                continue
            # the crossing of the positive real axis, between grid points i and i+1
            t = hq[i].imag / (hq[i].imag - hq[i + 1].imag) if hq[i].imag != hq[i + 1].imag else 0.0
            f = float(grid[i] * (grid[i + 1] / grid[i]) ** t)
            amplitude = 2.0 / np.pi * wave * abs(_response(A, b, C, dj, f, ts)[n + j, 0])       # counts
            if amplitude > 0.5:
                continue                   # the swing would cross more counts: no two-level relay there
            power = sum((2.0 * count / (m * np.pi) * abs(np.sin(m * np.pi * shares[j]))
                         * np.abs(_response(A, b, C, dj, m * f, ts)[:n, 0])) ** 2 / 2.0
                        for m in range(1, min(HARMONICS, int(nyquist / f)) + 1))
            hunt = Hunt(j, float(shares[j]), f, float(amplitude), np.sqrt(power))
            if best is None or hunt.torque_rms.max() > best.torque_rms.max():
                best = hunt
        if best is not None:
            found.append(best)
    return found


def prediction(d: Design) -> tuple[np.ndarray | None, list[Hunt] | None]:
    """Per axis, the torque RMS quantization causes in the regime of the run's steady state (the relay
    limit cycles summed as independent at standstill, the white-noise figure moving; None if the loop is
    not stable), and the hunts it comes from (None moving)."""
    if not at_rest(d.spec):
        return white_ripple(d), None
    found = hunts(d)
    if found is None:
        return None, None
    return np.sqrt(sum((h.torque_rms ** 2 for h in found), np.zeros(d.spec.n))), found


def predicted_ripple(d: Design) -> np.ndarray | None:
    """prediction's figure alone."""
    return prediction(d)[0]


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
