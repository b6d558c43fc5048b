"""Classical margins of the linearized discrete loop: gain, phase and delay margins, the sensitivity peak
and the disk margins, per axis (the loop broken at that axis's torque, the others closed) and per sync
component (broken at that component of the torque in the coupling matrix's coordinates; in the task modes of
the task force), by python-control.

The loop is the certificate's (certify.py): the generated step at rest at the operating point, with every
observer and the sensors' estimator, around the rigid plant `a s q'' = tau` sampled under a held torque, at
the nominal inertia (s = 1) and at the simulation's, and around the plants of `plants` (the compliant drives, an
arm's linearized rigid-body dynamics) sampled exactly. Breaking it at a direction b of the torque (read back
along c, c^T b = 1), the plant receives `tau_c + b (u - c^T tau_c)` and the loop's output is `y = c^T tau_c`:
for axis k, b = c = e_k; for sync component i, b = T^-1 e_i and c = T^T e_i (the i-th component of T tau).
Closing `u = y` gives back the certificate's loop, which `closure_error` checks on the poles.

The loop transfer is L = -y/u (negative feedback); S = 1/(1 + L), T = L/(1 + L). A gain margin is where L is
real and negative (phase crossover, interpolated by python-control on a log grid up to Nyquist, and the Nyquist
frequency itself, where L is real): the nearest factor above 1 that destabilizes is the gain margin, the
nearest below 1 the lower gain margin (the loops carry integrators: reducing their gain destabilizes too).
The delay margin is PM / omega_c at every gain crossover, the smallest.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.linalg

from ..spec.model import Law, Spec
from ..synthesis.law import Design
from . import twomass
from .certify import closed_loop_matrix, controller, plant_model

FREQUENCIES = 2000      # log grid points, from OMEGA_LOW_FACTOR x the slowest closed-loop pole to Nyquist
OMEGA_LOW_FACTOR = 1e-3
CLOSURE_TOL = 1e-9      # the loop closed again must have the certificate's poles to this backward error
CLOSURE_AGREE = 1e-12   # matrices this close need no pole-by-pole backward error (closure_error)


@dataclass(frozen=True)
class LoopMargins:
    name: str                   # "q1", or "e_s[1]" for a sync component
    where: str                  # where the loop is broken, in words
    plant: str                  # "nominal" | "simulated_inertia" | "compliant"
    sample_time: float
    gain_margin: float          # dB the loop gain may rise by (inf: no phase crossover above)
    lower_gain_margin: float    # dB it may fall by (inf: none below)
    phase_crossover: float | None   # rad/s of the nearer of the two
    phase_margin: float         # deg (inf: no gain crossover)
    gain_crossover: float | None    # rad/s of the smallest delay margin
    delay_margin: float         # s (inf: no gain crossover)
    sensitivity_peak: float     # Ms = max |S|
    sensitivity_peak_at: float  # rad/s
    disk_gain_margin: float     # dB (balanced disk, skew 0)
    disk_phase_margin: float    # deg
    closure_error: float        # how far the loop closed again is from the certificate's poles (closure_error())
    omega: np.ndarray = field(repr=False, compare=False)
    response: np.ndarray = field(repr=False, compare=False)     # L(e^{j omega Ts})
    closed_radius: float = 0.0  # spectral radius of the loop closed again (>= 1: the margins describe no stable loop)

    @property
    def delay_margin_samples(self) -> float:
        return self.delay_margin / self.sample_time


def judged(spec: Spec) -> bool:
    """Whether the margins are the loop's (a linear law everywhere) or only its linear part's."""
    return spec.control.law.type is Law.LINEAR and (spec.sync is None or spec.sync.law.type is Law.LINEAR)


@dataclass(frozen=True)
class Linearized:
    """The certificate's loop at one plant, linearized once for all the directions it is broken at: the next
    state z' = Fz z + Fv v, v the torque applied to the plant, and the controller's torque K z (z: plant,
    sensors, controller; certify.closed_loop_matrix's state), with the certificate's own closed-loop matrix."""
    Fz: np.ndarray
    Fv: np.ndarray
    K: np.ndarray
    certificate: np.ndarray

    def broken(self, b: np.ndarray, c: np.ndarray):
        """(A, B, C, D) of the loop broken at the torque direction b, read back along c: v = tau_c + b (u - y),
        y = c^T tau_c, so A = Fz + Fv (I - b c^T) K, B = Fv b, C = c^T K, D = 0."""
        beta, gamma = self.Fv @ np.asarray(b, dtype=float), np.asarray(c, dtype=float) @ self.K
        return self.closed - np.outer(beta, gamma), beta[:, None], gamma[None, :], np.zeros((1, 1))

    @functools.cached_property
    def closed(self) -> np.ndarray:
        """The loop closed, A + B C for every direction: Fz + Fv K."""
        return self.Fz + self.Fv @ self.K

    @functools.cached_property
    def poles(self) -> np.ndarray:
        """The closed loop's poles, every direction's (A + B C = `closed`)."""
        return np.linalg.eigvals(self.closed)


def linearize(d: Design, inertia_scale=None) -> Linearized:
    """`inertia_scale`: the plant, as certify.plant_model takes it (None, an inertia scale, or the compliant
    plant). Every plant is linear in the torque v (plant_model's `advance`), so Fz and Fv are taken at v = 0."""
    p, q, w, advance, p0 = plant_model(d, inertia_scale)
    tau_c, x, xn, sensor, sensor_next, sensor0 = controller(d, q, w)
    v = ca.SX.sym("v", d.spec.n)
    z = ca.vertcat(p, *sensor, x)
    z_next = ca.vertcat(advance(v), *sensor_next, xn)
    f = ca.Function("linearized", [z, v], [ca.jacobian(z_next, z), ca.jacobian(z_next, v), ca.jacobian(tau_c, z)])
    z0 = np.concatenate([p0, *sensor0, np.zeros(d.n_states)])
    Fz, Fv, K = (np.array(m) for m in f(z0, np.zeros(d.spec.n)))
    return Linearized(Fz, Fv, K, closed_loop_matrix(d, inertia_scale))


def broken_loop(d: Design, b: np.ndarray, c: np.ndarray, inertia_scale=None):
    """(A, B, C, D) of the certificate's loop broken at the torque direction b, read back along c (Linearized.broken)."""
    return linearize(d, inertia_scale).broken(b, c)


def directions(d: Design) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    """(name, where, b, c) of every loop to break: each axis's torque, then (modes with a coupling matrix)
    each sync component: of v = T tau, or in the task modes of v = T J^-T tau (the task force F = J^-T tau
    at the operating point, in T's coordinates)."""
    n = d.spec.n
    out = [(ax.name, f"the torque of {ax.name}", np.eye(n)[k], np.eye(n)[k]) for k, ax in enumerate(d.spec.axes)]
    if d.T is None:
        return out
    M, what = np.array(d.T, dtype=float), "T tau"
    if d.is_task:
        q = ca.SX.sym("q", n)
        J = np.array(ca.Function("J", [q], [ca.jacobian(d.h(q), q)])(np.array(d.operating_point, dtype=float)))
        M, what = M @ np.linalg.inv(J).T, "T J^-T tau (the task force)"
    M_inv = np.linalg.inv(M)
    for i in range(n):
        out.append((f"e_s[{i}]", f"component {i} of {what}, row {i} of the coupling matrix", M_inv[:, i], M[i, :]))
    return out


def closure_error(closed: np.ndarray, certificate: np.ndarray) -> float:
    """How far the loop closed again is from having the certificate's poles, both ways: the largest
    sigma_min(M - z I) / |M| over the eigenvalues z of the other matrix, both balanced by the certificate's
    diagonal scaling (the states' units differ by many decades). It is the backward error: z is an exact pole
    of a matrix that far from M. Unlike the distance between the eigenvalues it stays at rounding for the
    repeated poles of identical axes, where a pole moves by the square root of a perturbation. On the
    examples a loop closed with the wrong sign gives 1e-4 to 1e-2, a loop gain off by 0.1 % 1e-7 to 5e-6
    (tests/test_margins.py). When the two matrices agree to CLOSURE_AGREE (|M - other| / |M|) that agreement
    is returned: it bounds the backward error (M - z I = (other - z I) + (M - other), the first singular), and
    saves an SVD per pole, which at many axes is most of the margins' time."""
    _, (s, _) = scipy.linalg.matrix_balance(certificate, permute=False, separate=True)
    worst = 0.0
    pair = [M * (1.0 / s)[:, None] * s[None, :] for M in (closed, certificate)]
    norms = [max(np.linalg.norm(M, 2), 1e-300) for M in pair]
    agreement = float(np.linalg.norm(pair[0] - pair[1], 2)) / min(norms)
    if agreement <= CLOSURE_AGREE:
        return agreement
    for (M, other), norm in zip(((pair[0], pair[1]), (pair[1], pair[0])), norms):
        eye = np.eye(len(M))
        for z in np.linalg.eigvals(other):
            worst = max(worst, float(np.linalg.svd(M - z * eye, compute_uv=False)[-1]) / norm)
    return float(worst)


def _grid(poles: np.ndarray, ts: float, frequencies: int = FREQUENCIES) -> np.ndarray:
    """Log frequency grid from well below the slowest closed-loop pole to the Nyquist frequency."""
    nyquist = math.pi / ts
    rates = [abs(np.log(complex(z))) / ts for z in poles if abs(z) > 0]
    slowest = min([r for r in rates if r > 0] or [nyquist * 1e-4])
    low = min(slowest * OMEGA_LOW_FACTOR, nyquist * 1e-6)
    return np.logspace(math.log10(low), math.log10(nyquist), frequencies)


def response(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, z: np.ndarray) -> np.ndarray:
    """C (z I - A)^-1 B + D of a single-input single-output system at each z, from A's complex Schur form
    A = Q T Q^H: (z I - T) y = Q^H r by back substitution, every frequency at once, n^2/2 operations per
    frequency instead of an LU solve's n^3/3 (python-control's evaluation solves one frequency at a time).
    One step of iterative refinement (the residual of x = Q y in A's own coordinates, solved again) brings
    it to the accuracy of an LU solve near the integrators' poles, where the plain solve loses ~1e-9.
    (One Schur form of the closed loop for every direction, by Sherman-Morrison, was tried: it loses all
    accuracy where |L| exceeds about 1e6, 1 + gamma^T R beta being then a difference of nearly equal terms.)"""
    T, Q = scipy.linalg.schur(A.astype(complex), output="complex")
    QH = Q.conj().T
    bz = np.broadcast_to(B.astype(complex), (len(A), len(z)))

    def solve(r: np.ndarray) -> np.ndarray:
        rt, y = QH @ r, np.empty_like(r)
        for i in range(len(A) - 1, -1, -1):
            y[i] = (rt[i] + T[i, i + 1:] @ y[i + 1:]) / (z - T[i, i])
        return Q @ y

    x = solve(bz)
    x = x + solve(bz - (z[None, :] * x - A @ x))
    return C[0] @ x + D[0, 0]


def disk_margins(resp: np.ndarray) -> tuple[float, float]:
    """(gain dB, phase deg) of the balanced disk margin (skew 0) of a SISO loop from its response:
    alpha = 1 / max |S - 1/2|, gamma = (1 + alpha/2) / (1 - alpha/2), as python-control's disk_margins
    computes it for a SISO loop (tests/test_margins.py compares the two)."""
    alpha = 1.0 / float(np.max(np.abs(1.0 / (1.0 + resp) - 0.5)))
    if alpha >= 2.0:
        return math.inf, 90.0
    gamma = (1.0 + alpha / 2) / (1.0 - alpha / 2)
    return 20 * math.log10(gamma), math.degrees(math.acos(2.0 / (gamma + 1.0 / gamma)))


def crossover_margins(pms, wgcs) -> tuple[float, float | None, float]:
    """(phase margin deg, the crossover of the smallest delay margin rad/s, that delay margin s) from
    python-control's phase margins and gain crossovers (inf, None, inf: no crossover)."""
    pm, w_gc, delay = math.inf, None, math.inf
    for p, w in zip(np.atleast_1d(pms), np.atleast_1d(wgcs)):
        if not (np.isfinite(p) and np.isfinite(w) and w > 0):
            continue
        # the phase lag that takes L to -1 at this crossover, in [0, 360): python-control's figure is 180 + the
        # unwrapped phase, which past a resonance (the phase of a two-mass drive rises by 180 deg between its
        # anti-resonance and its resonance) can read -174 for an L at +6 deg, 174 deg from -1. The phase margin
        # is the smaller change of either sign that reaches -1 (p itself for 0 < p <= 180), the delay margin
        # the lag over the frequency.
        lag = float(p) % 360.0
        pm = min(pm, min(lag, 360.0 - lag))
        dm = math.radians(lag) / float(w)
        if dm < delay:
            delay, w_gc = dm, float(w)
    return pm, w_gc, delay


def loop_margins(d: Design, name: str, where: str, b, c, plant: str, inertia_scale=None,
                 frequencies: int = FREQUENCIES, lin: Linearized | None = None) -> LoopMargins:
    """One loop's margins; `lin`: the plant's linearization when the caller has it (`margins`: one per plant)."""
    import control          # here: python-control imports matplotlib, which `syncgen build` must not touch

    ts = d.spec.sample_time
    if lin is None:
        A, B, C, D = broken_loop(d, b, c, inertia_scale)
        certificate = closed_loop_matrix(d, inertia_scale)
    else:
        (A, B, C, D), certificate = lin.broken(b, c), lin.certificate
    closed = A + B @ C / (1.0 - D[0, 0])             # u = y
    closure = closure_error(closed, certificate)
    poles = np.linalg.eigvals(closed) if lin is None else lin.poles
    omega = _grid(poles, ts, frequencies)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")        # the grid's last point is the Nyquist frequency itself
        resp = -response(A, B, C, D, np.exp(1j * omega * ts))
        gms, pms, _, wpcs, wgcs, _ = control.stability_margins(control.frd(resp, omega, dt=ts), returnall=True)
    dgm, dpm = disk_margins(resp)
    gms, wpcs = list(np.atleast_1d(gms)), list(np.atleast_1d(wpcs))
    at_nyquist = resp[-1]
    if at_nyquist.real < 0 and abs(at_nyquist.imag) <= 1e-9 * abs(at_nyquist):
        gms.append(1.0 / abs(at_nyquist))
        wpcs.append(omega[-1])
    up = [(g, w) for g, w in zip(gms, wpcs) if np.isfinite(g) and g > 1]
    down = [(g, w) for g, w in zip(gms, wpcs) if np.isfinite(g) and 0 < g < 1]
    gm, w_up = min(up) if up else (math.inf, None)
    lgm, w_down = max(down) if down else (0.0, None)
    gm_db = 20 * math.log10(gm) if np.isfinite(gm) else math.inf
    lgm_db = -20 * math.log10(lgm) if lgm > 0 else math.inf
    w_pc = w_up if gm_db <= lgm_db else w_down
    pm, w_gc, delay = crossover_margins(pms, wgcs)
    S = np.abs(1.0 / (1.0 + resp))
    i = int(np.argmax(S))
    return LoopMargins(name, where, plant, ts, gm_db, lgm_db, None if w_pc is None else float(w_pc), pm, w_gc,
                       delay, float(S[i]), float(omega[i]), float(dgm), float(dpm), closure, omega, resp,
                       float(max(abs(poles))))


def plants(spec: Spec) -> list[tuple[str, object]]:
    """(label, plant) of the plants the certificate and the margins analyse: the nominal one (None), the
    simulation's inertia when it differs (its inertia scale), with simulation.plant.dynamics the arm linearized at
    the operating point (dynamicscheck.linearized), and when some axis is a two-mass drive the compliant plant at
    the simulation's inertia (both twomass.SampledPlant)."""
    scale = spec.simulation.plant.inertia_scale
    out = [("nominal", None)] + ([("simulated_inertia", scale)] if any(v != 1.0 for v in scale) else [])
    if spec.simulation.plant.dynamics is not None:
        from .dynamicscheck import linearized
        out.append(("rigid_body", linearized(spec)))
    return out + ([("compliant", twomass.sampled(spec))] if spec.simulation.plant.any_compliant else [])


def margins(d: Design) -> list[LoopMargins]:
    """Every loop's margins, at the nominal plant and (when the simulation scales the inertia) the simulated."""
    out = []
    for plant, scale in plants(d.spec):
        lin = linearize(d, scale)
        out += [loop_margins(d, name, where, b, c, plant, scale, lin=lin) for name, where, b, c in directions(d)]
    return out
