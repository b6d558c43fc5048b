"""The validation simulation written as a plain numpy loop: the baseline of the simulation throughput.

Same controller (disturbance observer, error map, sigma, equivalent-control observer, linear law,
saturation, bumpless start, coupled control's two loops) and the same plant (RK4 with the torque
held over the sample, viscous and smoothed Coulomb friction, a chain of coupling springs, load, step
disturbance) as the generated `<name>_sim.c`, one sample at a time with numpy arrays, the way one
would prototype it in Python. The matrices and discrete gains come from the syncgen design, so the
law is the same; `run.py` checks that the trajectory matches the compiled simulation's CSV.
"""

from __future__ import annotations

import math

import numpy as np

from syncgen.emit.codegen import COULOMB_WIDTH
from syncgen.synthesis import Design
from syncgen.spec import Law, Mode


class NumpyController:
    """One controller instance; `step` is one sample of the generated `<name>_step`."""

    def __init__(self, d: Design):
        spec = d.spec
        n, ts = spec.n, spec.sample_time
        for loop in (spec.control, spec.sync):
            if loop is not None and loop.law.type is not Law.LINEAR:
                raise NotImplementedError("the numpy baseline implements the linear law only")
        self.n = n
        self.cc = spec.coupling.mode is Mode.COUPLED_CONTROL
        self.a = np.array([ax.inertia for ax in spec.axes])
        self.has_dob = bool(spec.dob_gain)
        self.gd = np.array(d.gains["dob"]) if self.has_dob else np.zeros(n)
        self.tsgd = ts * self.gd
        self.gda = self.gd * self.a
        main = next(b.name for b in d.blocks if b.name != "dob" and b.name != "sync")
        self.gz = np.array(d.gains[main])
        self.tsgz = ts * self.gz
        self.C = np.array(spec.control.C)
        self.K = np.array(spec.control.law.gain)
        self.limit = np.array([ax.torque_limit if ax.torque_limit is not None else np.inf for ax in spec.axes])
        self.G = np.array(d.G, dtype=float)
        self.M = np.diag(self.a) @ d.G_inv               # tau_con = A_n G^-1 f_z
        self.GAinv = self.G @ np.diag(1.0 / self.a)      # applied f_z = G A_n^-1 (tau - tauhat)
        if self.cc:
            self.T = np.array(d.T, dtype=float)
            self.LTinv = spec.coupling.lam * np.linalg.inv(self.T)
            self.gs = np.array(d.gains["sync"])
            self.tsgs = ts * self.gs
            self.Cs = np.array(spec.sync.C)
            self.Ks = np.array(spec.sync.law.gain)
            # the tracking observer's input: its own loop's output (paper) or the whole applied acceleration
            self.paper = (getattr(spec.coupling, "formulation", None) or "paper") == "paper"
        self.reenable_tracking = d.reenable_block == "tracking"
        self.init()

    def init(self) -> None:
        n = self.n
        self.xd, self.xz, self.xs = np.zeros(n), np.zeros(n), np.zeros(n)
        self.st_d, self.st_z, self.st_s = np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, bool)
        self.en = np.ones(n)

    def set_tracking_enabled(self, axis: int, enabled: bool) -> None:
        if not 0 <= axis < self.n:
            return
        if enabled and self.en[axis] == 0.0 and self.reenable_tracking:
            self.st_z[axis] = False
        self.en[axis] = 1.0 if enabled else 0.0

    def step(self, q, dq, ref, dref, dist=None):
        """(status, tau) like `<name>_step`; `dist`, the sensors' observer's disturbance estimate, is the
        compensation where the spec has no disturbance_observer."""
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq)) and np.all(np.isfinite(ref))
                and np.all(np.isfinite(dref))):
            return 1, np.zeros(self.n)
        gaw = self.gda * dq
        tauhat = np.where(self.st_d, self.xd - gaw, 0.0) if self.has_dob else np.zeros(self.n)
        if dist is not None:
            tauhat = dist
        xid = tauhat + gaw
        e = q - ref
        de = dq - dref
        if self.cc:
            sigma = self.C * e + de
            fhat = np.where(self.st_z, self.xz - self.gz * sigma, 0.0)
            xi = fhat + self.gz * sigma
            f = fhat - self.K * sigma
            sigma_s = self.Cs * (self.T @ e) + self.T @ de
            fhat_s = np.where(self.st_s, self.xs - self.gs * sigma_s, 0.0)
            xi_s = fhat_s + self.gs * sigma_s
            f_s = fhat_s - self.Ks * sigma_s
            acc_s = self.LTinv @ f_s
            tau = np.clip(self.a * (self.en * f) + self.a * acc_s + tauhat, -self.limit, self.limit)
            u = (tau - tauhat) / self.a - acc_s if self.paper else (tau - tauhat) / self.a
            xz = xi + self.tsgz * (u - xi + self.gz * sigma)
            xs = xi_s + self.tsgs * (f_s - xi_s + self.gs * sigma_s)
        else:
            sigma = self.C * (self.G @ e) + self.G @ de
            fhat = np.where(self.st_z, self.xz - self.gz * sigma, 0.0)
            xi = fhat + self.gz * sigma
            f = fhat - self.K * sigma
            tau = np.clip(self.en * (self.M @ f) + tauhat, -self.limit, self.limit)
            xz = xi + self.tsgz * (self.GAinv @ (tau - tauhat) - xi + self.gz * sigma)
            xs = self.xs
        xd = xid + self.tsgd * (tau - xid + self.gda * dq)
        if not (np.all(np.isfinite(tau)) and np.all(np.isfinite(xz)) and np.all(np.isfinite(xd))):
            return 1, np.zeros(self.n)
        self.xd, self.xz, self.xs = xd, xz, xs
        self.st_d[:] = True
        self.st_z[:] = True
        self.st_s[:] = True
        return 0, tau


class NumpyPlant:
    """The simulation's true plant, RK4 with the torque held over the sample."""

    def __init__(self, d: Design):
        spec = d.spec
        p = spec.simulation.plant
        self.ts = spec.sample_time
        self.inertia = np.array([ax.inertia * s for ax, s in zip(spec.axes, p.inertia_scale)])
        self.viscous = np.array(p.viscous)
        self.coulomb = np.array(p.coulomb)
        self.load = np.array(p.load)
        self.step_torque = np.array(p.step_disturbance.torque if p.step_disturbance else [0.0] * spec.n)
        self.step_at = p.step_disturbance.at if p.step_disturbance else -1.0
        self.spring = p.coupling_stiffness

    def deriv(self, t, q, w, tau):
        f = tau - self.viscous * w - self.coulomb * np.tanh(w / COULOMB_WIDTH) - self.load
        f[1:] -= self.spring * (q[1:] - q[:-1])
        f[:-1] -= self.spring * (q[:-1] - q[1:])
        if self.step_at >= 0.0 and t >= self.step_at:
            f -= self.step_torque
        return w, f / self.inertia

    def rk4(self, t, q, w, tau):
        h = self.ts
        k1q, k1w = self.deriv(t, q, w, tau)
        k2q, k2w = self.deriv(t + 0.5 * h, q + 0.5 * h * k1q, w + 0.5 * h * k1w, tau)
        k3q, k3w = self.deriv(t + 0.5 * h, q + 0.5 * h * k2q, w + 0.5 * h * k2w, tau)
        k4q, k4w = self.deriv(t + h, q + h * k3q, w + h * k3w, tau)
        q = q + h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
        w = w + h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w)
        return q, w


def simulate(d: Design, steps: int, record_every: int) -> dict:
    """Run `steps` samples of the validation simulation; returns the recorded rows and the last state.

    Rows are recorded like the C simulation's CSV (every `record_every` samples: t, q before the
    plant update); the per-sample bookkeeping (max |tau|, rejected steps) is kept too."""
    spec = d.spec
    sim = spec.simulation
    n, ts = spec.n, spec.sample_time
    ctl, plant = NumpyController(d), NumpyPlant(d)
    ref_value = np.array(sim.reference.value)
    freq = sim.reference.frequency
    sensors = spec.sensors
    if sensors is not None and sensors.estimator == "pll":
        raise NotImplementedError("the numpy baseline implements the difference and observer estimators")
    counts = np.array(sensors.counts_per_unit) if sensors is not None else None
    vf = -np.expm1(-np.array(sensors.bandwidth) * ts) if sensors is not None else None
    observer = sensors is not None and sensors.estimator == "observer"
    if observer:                 # the current-form observer of (q, w, d), deviation form (estimator.py)
        M = np.array(d.gains["observer"])
        a = np.array([ax.inertia for ax in spec.axes])
        p_dev, w_hat, d_hat, u_prev = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
        compensates = not spec.dob_gain
    events = sorted((max(0, math.ceil(ev.at / ts - 1e-9)), ev.axis, ev.tracking == "restored")
                    for ev in sim.events)

    def measure(q):
        return np.floor(q * counts + 0.5) / counts if counts is not None else q

    q, w = np.zeros(n), np.zeros(n)
    vel = np.zeros(n)
    qm_prev = measure(q)
    max_tau = np.zeros(n)
    rejected, next_event = 0, 0
    rows = []
    for k in range(steps):
        t = k * ts
        while next_event < len(events) and events[next_event][0] <= k:
            ctl.set_tracking_enabled(events[next_event][1], events[next_event][2])
            next_event += 1
        qm = measure(q)
        if freq > 0.0:
            r = ref_value * math.sin(2 * math.pi * freq * t)
            dr = ref_value * (2 * math.pi) * freq * math.cos(2 * math.pi * freq * t)
        else:
            r, dr = ref_value, np.zeros(n)
        dist, q_in = None, qm
        if observer:
            dy = qm - qm_prev if k > 0 else np.zeros(n)
            acc = (u_prev - d_hat) / a
            nu = dy - (p_dev + ts * w_hat + 0.5 * ts * ts * acc)
            p_new, w_new, d_new = (M[:, 0] - 1.0) * nu, w_hat + ts * acc + M[:, 1] * nu, d_hat + M[:, 2] * nu
            q_in, vel = qm + p_new, w_new
            dist = d_new if compensates else None
        elif vf is not None:
            vel = vel + vf * (((qm - qm_prev) / ts if k > 0 else 0.0) - vel)
        else:
            vel = w
        qm_prev = qm
        status, tau = ctl.step(q_in, vel, r, dr, dist)
        if observer and status == 0:
            p_dev, w_hat, d_hat, u_prev = p_new, w_new, d_new, tau
        rejected += status != 0
        max_tau = np.maximum(max_tau, np.abs(tau))
        if k % record_every == 0:
            rows.append((t, q.copy()))
        q, w = plant.rk4(t, q, w, tau)
    return {"rows": rows, "q": q, "w": w, "max_abs_tau": max_tau, "rejected_steps": rejected}
