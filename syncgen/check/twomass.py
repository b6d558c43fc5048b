"""Compliant (two-mass) drives of the simulation's plant (simulation.plant.load_inertia > 0): their resonance and
anti-resonance, and the plant the certificate and the margins analyse besides the rigid one, sampled exactly under
the held torque (docs/derivation.md "Compliant drives").

Axis k's true inertia J = a_k s_k splits into the motor side J_m = J - J_l and the load J_l, joined by a
transmission of stiffness k and damping d:

    J_m q_m'' = tau - k (q_m - q_l) - d (w_m - w_l),     J_l q_l'' = k (q_m - q_l) + d (w_m - w_l)

(friction, loads and the neighbour springs left out, as the certificate leaves them out of the rigid plant). The
measured position and velocity are the encoder's side's. Undamped, the transfer from tau to q_m is
(J_l s^2 + k) / (s^2 (J_m J_l s^2 + k (J_m + J_l))): the anti-resonance omega_a = sqrt(k / J_l) (the zeros, the
load held still by its own inertia) lies below the first resonance omega_r = sqrt(k (J_m + J_l) / (J_m J_l)).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..spec.model import Spec


@dataclass(frozen=True)
class Resonance:
    axis: int
    name: str
    j_m: float          # the motor side's inertia
    j_l: float          # the load's
    stiffness: float
    damping: float
    encoder: str        # motor | load

    @property
    def omega_r(self) -> float:
        """rad/s: the first resonance of the undamped two-mass drive."""
        return math.sqrt(self.stiffness * (self.j_m + self.j_l) / (self.j_m * self.j_l))

    @property
    def omega_a(self) -> float:
        """rad/s: its anti-resonance (the zeros of tau -> q_m)."""
        return math.sqrt(self.stiffness / self.j_l)

    @property
    def damping_ratio(self) -> float:
        """Of the relative motion s^2 + d (1/J_m + 1/J_l) s + omega_r^2."""
        return self.damping * (1.0 / self.j_m + 1.0 / self.j_l) / (2.0 * self.omega_r)


def true_inertia(spec: Spec) -> list[float]:
    return [ax.inertia * s for ax, s in zip(spec.axes, spec.simulation.plant.inertia_scale)]


def resonances(spec: Spec) -> list[Resonance]:
    """Every compliant axis's two-mass drive, at the simulation's true inertia."""
    p = spec.simulation.plant
    out = []
    for k, (ax, a) in enumerate(zip(spec.axes, true_inertia(spec))):
        if p.compliant(k):
            j_m, j_l, stiff, damp = p.two_mass(k, a)
            out.append(Resonance(k, ax.name, j_m, j_l, stiff, damp, p.encoder[k]))
    return out


@dataclass(frozen=True)
class SampledPlant:
    """The compliant plant sampled under a held torque: z[k+1] = A z + B tau, measured q = Cq z, w = Cw z. The
    state is (q, w) of every axis (the motor side of a compliant one), then (q_l, w_l) of each compliant axis."""
    A: np.ndarray
    B: np.ndarray
    Cq: np.ndarray
    Cw: np.ndarray
    P: np.ndarray                  # the state at rest at positions q0: P q0
    labels: tuple[str, ...]        # the certificate's name of each state
    A_continuous: np.ndarray
    B_continuous: np.ndarray


def continuous(spec: Spec) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]:
    """(A, B, Cq, Cw, P, labels) of the continuous LTI plant, rigid axes and compliant ones."""
    n, res = spec.n, resonances(spec)
    m = len(res)
    nz = 2 * n + 2 * m
    A, B = np.zeros((nz, nz)), np.zeros((nz, n))
    Cq, Cw, P = np.zeros((n, nz)), np.zeros((n, nz)), np.zeros((nz, n))
    inertia = true_inertia(spec)
    for k in range(n):
        A[k, n + k] = 1.0
        B[n + k, k] = 1.0 / inertia[k]
        Cq[k, k], Cw[k, n + k], P[k, k] = 1.0, 1.0, 1.0
    for j, r in enumerate(res):
        k, ql, wl = r.axis, 2 * n + j, 2 * n + m + j
        qm, wm = k, n + k
        A[ql, wl] = 1.0
        for row, mass, sign in ((wm, r.j_m, -1.0), (wl, r.j_l, 1.0)):
            A[row, qm] += sign * r.stiffness / mass
            A[row, ql] -= sign * r.stiffness / mass
            A[row, wm] += sign * r.damping / mass
            A[row, wl] -= sign * r.damping / mass
        B[wm, k] = 1.0 / r.j_m
        P[ql, k] = 1.0
        if r.encoder == "load":
            Cq[k], Cw[k] = np.eye(nz)[ql], np.eye(nz)[wl]
    labels = (["plant.q"] * n + ["plant.w"] * n + ["plant.q_load"] * m + ["plant.w_load"] * m)
    return A, B, Cq, Cw, P, tuple(labels)


@functools.lru_cache(maxsize=8)
def sampled(spec: Spec) -> SampledPlant:
    """The exact zero-order-hold discretization: expm([[A, B], [0, 0]] Ts) = [[Ad, Bd], [0, I]]."""
    A, B, Cq, Cw, P, labels = continuous(spec)
    return sampled_lti(A, B, Cq, Cw, P, labels, spec.sample_time)


def sampled_lti(A: np.ndarray, B: np.ndarray, Cq: np.ndarray, Cw: np.ndarray, P: np.ndarray, labels, ts: float
                ) -> SampledPlant:
    """A continuous LTI plant sampled exactly under the held torque: expm([[A, B], [0, 0]] Ts) = [[Ad, Bd], [0, I]]."""
    nz, n = B.shape
    M = np.zeros((nz + n, nz + n))
    M[:nz, :nz], M[:nz, nz:] = A, B
    E = scipy.linalg.expm(M * ts)
    return SampledPlant(E[:nz, :nz], E[:nz, nz:], Cq, Cw, P, tuple(labels), A, B)
