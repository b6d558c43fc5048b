"""The convergence law Psi(sigma), explicit, and the implicit discretization of the sliding law.

Derived in docs/derivation.md ("Equivalent-control observer and the law", "Implicit sliding mode").

Explicit (the default): Psi = K s, U sat(s/phi) (U sign(s) without phi) or K |s|^rho sign(s), each
component of the loop's sigma, and f_z = fhat - Psi with fhat the observer's estimate of the whole
equivalent control.

Implicit (`discretization: implicit`, sliding law only): under the held torque the exact sampled
plant gives, per component with beta = Ts (1 + C Ts / 2),

    sigma[k+1] = sigma[k] + Ts C de_z[k] + beta (f_z[k] - r[k])

where Ts C de_z is known at step k and r (the disturbance observer's residual, the reference's
acceleration) is not. The law splits the equivalent control accordingly:

    fhat  = -Ts C de_z / beta + rhat           rhat observed from the exact discrete model
    Psi   = U sat(sigma / (phi + beta U))      the unique Psi in U sat(sigma[k+1]/phi) (U sgn(sigma[k+1])
                                               for phi = 0) with sigma[k+1] = sigma[k] - beta Psi
    rhat  = xi - h sigma,   h = g Ts / beta
    xi'   = xi + Ts g (f_applied - xi + h sigma) + h Ts C de_z

so that rhat[k+1] = e^(-L Ts) rhat[k] + (1 - e^(-L Ts)) r[k] exactly, and inside |sigma| <= beta U
(no boundary layer) sigma[k+1] = beta (rhat[k] - r[k]): zero, to rounding, once rhat = r.
With `compensation: one_sample` g Ts = 1 (the limit L -> inf): rhat[k+1] = r[k], the last sample's residual,
so sigma[k+1] = beta (r[k-1] - r[k]) = O(Ts^2) for a smoothly changing r instead of the lag's beta r'/g = O(Ts).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import SpecError
from ..spec.model import Law, Mode, Spec

__all__ = ["IMPLICIT", "ONE_SAMPLE", "ImplicitLoop", "beta", "check_implicit", "explicit"]

IMPLICIT = "implicit"
ONE_SAMPLE = "one_sample"


def explicit(law, sigma: ca.SX, k: int) -> ca.SX:
    """The convergence law, component k: linear K s, sliding U sat(s/phi), finite-time K|s|^rho sign(s)."""
    gain = law.gain[k]
    phi = law.boundary_layer[k] if law.boundary_layer else None
    s = sigma[k]
    if law.type is Law.LINEAR:
        return gain * s
    if law.type is Law.SLIDING:
        if phi is None:
            return gain * ca.sign(s)
        return gain * ca.fmin(ca.fmax(s / phi, -1.0), 1.0)
    # finite time: K |s|^rho sign(s); inside the boundary layer the line through (phi, K phi^rho)
    outer = gain * ca.fabs(s) ** law.rho * ca.sign(s)
    if phi is None:
        return outer
    return ca.if_else(ca.fabs(s) < phi, gain * phi ** (law.rho - 1.0) * s, outer)


def beta(C, ts: float) -> np.ndarray:
    """d sigma[k+1] / d f_z[k] per component: Ts (1 + C Ts / 2), from the exact ZOH double integrator."""
    return ts * (1.0 + np.asarray(C, dtype=float) * ts / 2.0)


class ImplicitLoop:
    """The implicit sliding law of one loop: fhat, the observer state xi (as started), f and the update."""

    def __init__(self, loop, g: np.ndarray, sigma: ca.SX, de_z: ca.SX, xi: ca.SX, started: ca.SX, ts: float):
        """`g` the loop's injection gains, `de_z` = G de, `xi` and `started` the loop's observer block."""
        n = sigma.shape[0]
        C = np.asarray(loop.C, dtype=float)
        b = beta(C, ts)
        if loop.law.compensation == ONE_SAMPLE:        # g Ts = 1: rhat[k+1] = r[k], deadbeat
            g = np.full(n, 1.0 / ts)
        self.beta, self.h, self.ts, self.g = b, g * ts / b, ts, g
        self.sigma = sigma
        self.drift = ca.DM(ts * C) * de_z                    # Ts C de_z: sigma's known change over the step
        h_sigma = ca.DM(self.h) * sigma
        rhat = ca.vertcat(*[ca.if_else(started[k], xi[k] - h_sigma[k], 0) for k in range(n)])
        self.xi = rhat + h_sigma
        self.fhat = -ca.DM(1.0 / b) * self.drift + rhat       # the discrete equivalent control's estimate
        law = loop.law
        phi = law.boundary_layer or (0.0,) * n
        width = [p + bk * u for p, bk, u in zip(phi, b, law.gain)]     # phi + beta U
        self.psi = ca.vertcat(*[law.gain[k] * ca.fmin(ca.fmax(sigma[k] / width[k], -1.0), 1.0)
                                for k in range(n)])
        self.f = self.fhat - self.psi

    def next_state(self, f_applied):
        """xi' = xi + Ts g (f_applied - xi + h sigma) + h Ts C de_z: rhat fed the residual of the exact model."""
        g, h = ca.DM(self.g), ca.DM(self.h)
        return self.xi + self.ts * g * (f_applied - self.xi + h * self.sigma) + h * self.drift


def check_implicit(spec: Spec) -> None:
    """Refuse the implicit law where its one-step prediction does not hold: coupled_control, whose tracking
    and sync loops share the torque (each loop's prediction would miss the other's part)."""
    if spec.coupling.mode is not Mode.COUPLED_CONTROL:
        return
    for path, loop in (("control", spec.control), ("control.sync", spec.sync)):
        if loop is None or loop.law.discretization != IMPLICIT:
            continue
        where = f"{path}.law.discretization"     # control first: a sync loop without its own law copies it
        raise SpecError("discretization: implicit does not apply to mode 'coupled_control': its tracking and "
                        "sync loops drive the same torque, and each loop's one-step prediction of its sigma "
                        "would miss the other loop's part (the two deadbeat corrections add up); use it in "
                        "tracking, sync or coupled_error, or an explicit law here",
                        path=where, line=spec.line_of(where), source=spec.source)
