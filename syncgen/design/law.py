"""The design stage: matrices, regularity checks and the whole control step as a CasADi function.

The step is derived in docs/derivation.md. In short, per sample k:

    tauhat  = xi_d - g_d a w                      disturbance observer estimate (per axis)
    e_z     = G (q - ref),  de_z = G (dq - dref)  control error and its rate
    sigma   = C e_z + de_z                        generalized error
    fhat    = xi_z - g_z sigma                    equivalent-control estimate
    f_z     = fhat - Psi(sigma)                   desired error acceleration
    tau     = sat(en * A_n G^-1 f_z + tauhat)     torque, saturated to the limits
    xi_d'   = xi_d + Ts g_d (tau - xi_d + g_d a w)          fed the applied torque
    xi_z'   = xi_z + Ts g_z (f_applied - xi_z + g_z sigma)  fed the applied f_z

Observers are discretized with the injection gain g = (1 - exp(-l Ts)) / Ts in place of l: the
estimate then obeys exactly  that[k+1] = e^(-l Ts) that[k] + (1 - e^(-l Ts)) d  for a double
integrator under a held torque (derivation in docs/derivation.md), for every l > 0.
Until a state has `started` (its first step after init or re-enable) its estimate is taken as zero
and its observer state set to match: a bumpless start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..errors import SpecError
from ..spec.model import Law, Loop, Mode, Spec, TASK_MODES
from . import cemit, structure, taskspace

COND_WARN = 1.0e3                                   # verify fails above this (exit 1)
COND_HARD = {"double": 1.0e10, "float": 1.0e5}      # the spec is rejected above this (exit 2)


@dataclass(frozen=True)
class Regularity:
    """Rank and conditioning of one matrix, from its singular values."""
    label: str           # "T", "Omega", "G"
    path: str            # the spec key it comes from
    rank: int
    n: int
    cond: float
    sigma_min: float
    sigma_max: float


@dataclass(frozen=True)
class StateBlock:
    name: str            # dob | tracking | coupled | sync
    offset: int
    size: int
    what: str            # for the generated header


@dataclass(frozen=True)
class Design:
    spec: Spec
    T: np.ndarray | None
    S: np.ndarray | None
    Omega: np.ndarray | None
    G: np.ndarray               # error map of the (main) loop
    G_inv: np.ndarray
    regularity: tuple[Regularity, ...]
    omega_singular_scales: tuple[float, ...]   # s > 0 with I + s diag(alpha) S T singular
    blocks: tuple[StateBlock, ...]
    n_states: int
    reenable_block: str | None                 # the block whose component k restarts when axis k is re-enabled
    step: ca.Function = field(repr=False)      # (x, started, en, q, dq, ref, dref) -> (tau, x_next)
    kernel: cemit.Kernel | None = field(repr=False)   # the step as C statements (reads x..dref, writes tau, xn)
    gains: dict = field(repr=False, default_factory=dict)   # discrete observer gains, for reports
    casadi_version: str = ca.__version__
    h: ca.Function | None = field(repr=False, default=None)  # q -> h(q) (task modes; else the identity)
    task_check: taskspace.TaskCheck | None = None              # J's regularity over the domain
    operating_point: tuple[float, ...] = ()                    # q where the certificate linearizes

    @property
    def is_task(self) -> bool:
        return self.task_check is not None


def injection_gain(l: float, ts: float) -> float:
    """Observer injection gain whose discrete pole is exp(-l Ts)."""
    return -math.expm1(-l * ts) / ts


def regularity(M: np.ndarray, label: str, path: str, real: str, source_spec: Spec | None = None) -> Regularity:
    """SVD-based rank and condition number; raises SpecError past numerical regularity."""
    sv = np.linalg.svd(M, compute_uv=False)
    n = M.shape[0]
    tol = sv[0] * n * np.finfo(float).eps if sv[0] > 0 else 0.0
    rank = int(np.sum(sv > tol))
    cond = float(sv[0] / sv[-1]) if sv[-1] > tol else math.inf
    reg = Regularity(label, path, rank, n, cond, float(sv[-1]), float(sv[0]))
    line = source_spec.line_of(path) if source_spec else None
    src = source_spec.source if source_spec else ""
    if rank < n:
        raise SpecError(f"{label} is singular (rank {rank} of {n}, smallest singular value {sv[-1]:.3g})",
                        path=path, line=line, source=src)
    if cond > COND_HARD[real]:
        raise SpecError(f"{label} is numerically singular: condition number {cond:.3g} exceeds the hard limit "
                        f"{COND_HARD[real]:.0e} for real: {real}", path=path, line=line, source=src)
    return reg


def singular_scales(alpha: np.ndarray, ST: np.ndarray) -> tuple[float, ...]:
    """Every s > 0 at which I + s diag(alpha) S T is singular: s = -1/mu for each negative real
    eigenvalue mu of diag(alpha) S T. For a scalar alpha (all equal), alpha * s are the singular alphas."""
    mus = np.linalg.eigvals(np.diag(alpha) @ ST)
    scale = max(1.0, float(np.max(np.abs(mus)))) if len(mus) else 1.0
    out = sorted({round(-1.0 / mu.real, 12) for mu in mus
                  if abs(mu.imag) <= 1e-9 * scale and mu.real < -1e-12 * scale})
    return tuple(out)


def _psi(law, sigma: ca.SX, k: int) -> ca.SX:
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


class _LoopSX:
    """One generalized-error loop: sigma, the equivalent-control estimate and the law's output."""

    def __init__(self, loop: Loop, M: np.ndarray, e, de, xi, started, ts: float):
        """The loop on e_z = M e: sigma = C M e + M de, or M (c e + de) with one product when C = c I."""
        n = e.shape[0]
        self.g = np.array([injection_gain(l, ts) for l in loop.observer_gain])
        self.ts = ts
        if all(c == loop.C[0] for c in loop.C):
            self.sigma = structure.apply(M, loop.C[0] * e + de)
        else:
            self.sigma = ca.diag(ca.DM(loop.C)) @ structure.apply(M, e) + structure.apply(M, de)
        g_sigma = ca.DM(self.g) * self.sigma
        self.fhat = ca.vertcat(*[ca.if_else(started[k], xi[k] - g_sigma[k], 0) for k in range(n)])
        self.xi = self.fhat + g_sigma
        self.f = self.fhat - ca.vertcat(*[_psi(loop.law, self.sigma, k) for k in range(n)])

    def next_state(self, f_applied):
        """Observer update, fed the f actually applied."""
        g = ca.DM(self.g)
        return self.xi + self.ts * g * (f_applied - self.xi + g * self.sigma)


def design(spec: Spec, emit_c: bool = True, check_domain: bool = True) -> Design:
    """Check the spec's matrices and derive the control step (and its C text, unless emit_c is False)."""
    n, ts, mode = spec.n, spec.sample_time, spec.coupling.mode
    task = mode in TASK_MODES
    # the task modes are the configuration modes on e_h = h(q) - h_ref, with G(q) = G J(q)
    mode = {Mode.TASK: Mode.TRACKING, Mode.TASK_SYNC: Mode.SYNC, Mode.TASK_COUPLED_ERROR: Mode.COUPLED_ERROR}.get(
        mode, mode)
    a = np.array([ax.inertia for ax in spec.axes])
    regs: list[Regularity] = []
    T = S = Omega = None
    scales: tuple[float, ...] = ()
    if spec.coupling.matrix is not None:
        T = np.array(spec.coupling.matrix, dtype=float)
        regs.append(regularity(T, "T", "coupling.matrix", spec.real, spec))
    if mode is Mode.COUPLED_ERROR:
        d = np.diag(T)
        if np.any(d == 0):
            k = int(np.flatnonzero(d == 0)[0])
            raise SpecError(f"T[{k}][{k}] is 0: coupled_error needs S = diag(sign(diag T)) and so a diagonal "
                            "without zeros", path="coupling.matrix", line=spec.line_of("coupling.matrix"),
                            source=spec.source)
        S = np.diag(np.sign(d))
        alpha = np.array(spec.coupling.alpha)
        scales = singular_scales(alpha, S @ T)
        Omega = np.eye(n) + np.diag(alpha) @ S @ T
        try:
            regs.append(regularity(Omega, "Omega = I + alpha S T", "coupling.alpha", spec.real, spec))
        except SpecError as exc:
            near = min(scales, key=lambda s: abs(s - 1.0)) if scales else None
            hint = ""
            if near is not None:
                hint = (f"; Omega is singular at alpha = {alpha[0] * near:.6g}" if np.all(alpha == alpha[0])
                        else f"; Omega is singular at {near:.6g} x the given alpha")
            raise SpecError(exc.message + hint, path=exc.path, line=exc.line, source=exc.source) from None
    G = {Mode.TRACKING: np.eye(n), Mode.SYNC: T, Mode.COUPLED_ERROR: Omega,
         Mode.COUPLED_CONTROL: np.eye(n)}[mode]
    G_inv = np.linalg.inv(G)

    blocks: list[StateBlock] = []

    def block(name: str, what: str) -> StateBlock:
        b = StateBlock(name, sum(x.size for x in blocks), n, what)
        blocks.append(b)
        return b

    if spec.dob_gain:
        block("dob", "disturbance observer states xi_d (estimate tauhat = xi_d - g_d a w)")
    main_name = {Mode.TRACKING: "tracking", Mode.COUPLED_CONTROL: "tracking"}.get(mode, "coupled")
    block(main_name, "equivalent-control observer states of the loop on e_z = G e (fhat = xi - g sigma)")
    if mode is Mode.COUPLED_CONTROL:
        block("sync", "equivalent-control observer states of the sync loop on e_s = T e")
    nx = sum(b.size for b in blocks)
    bmap = {b.name: b for b in blocks}

    x = ca.SX.sym("x", nx)
    started = ca.SX.sym("started", nx)
    en = ca.SX.sym("en", n)
    q, dq, ref, dref = (ca.SX.sym(s, n) for s in ("q", "dq", "ref", "dref"))

    def part(v, name):
        b = bmap[name]
        return v[b.offset:b.offset + b.size]

    task_check = None
    op_point = tuple([0.0] * n)
    if task:
        h = taskspace.build(spec, q)
        J = ca.jacobian(h, q)
        task_check = taskspace.check_domain(spec, q, J, COND_HARD[spec.real], grid=check_domain)
        for ax, (lo, hi), q0 in zip(spec.axes, spec.task.domain, spec.simulation.initial_position):
            if not lo <= q0 <= hi:
                raise SpecError(f"must lie inside task.domain: {ax.name} = {q0:g} is outside [{lo:g}, {hi:g}] "
                                "(the simulated plant starts there)", path="simulation.initial_position",
                                line=spec.line_of("simulation.initial_position"), source=spec.source)
        op_point = tuple(float(v) for v in taskspace.operating_point(spec))
        Jdq = ca.jacobian(J @ dq, q) @ dq                     # dJ/dt dq, by AD
        e, de = h - ref, J @ dq - dref
        GJ = ca.DM(G) @ J                                      # G(q) = G J(q)
        GJdq = ca.DM(G) @ Jdq
        gate = ca.vertcat(sum(ca.if_else(ca.logic_or(q[k] < lo, q[k] > hi), 1, 0)
                              for k, lo, hi in taskspace.finite_domain(spec)) if taskspace.finite_domain(spec)
                          else ca.DM(0), taskspace.regularity_ratio(J) if not task_check.linear else ca.DM(1))
    else:
        h = q
        e = q - ref                       # formed first: in float it is exact near the reference
        de = dq - dref
    A = ca.DM(a)
    gains: dict = {}
    if spec.dob_gain:
        gd = ca.DM([injection_gain(l, ts) for l in spec.dob_gain])
        gains["dob"] = [float(v) for v in np.array(gd).ravel()]
        gaw = gd * A * dq
        tauhat = ca.vertcat(*[ca.if_else(part(started, "dob")[k], part(x, "dob")[k] - gaw[k], 0)
                              for k in range(n)])
        xid = tauhat + gaw
    else:
        tauhat = ca.DM.zeros(n)

    limits = [ax.torque_limit for ax in spec.axes]
    unsaturated = []      # what saturation (and sign()) could hide a NaN or infinity in: checked by the wrapper

    def saturate(tau):
        unsaturated.append(ca.sum1(tau))
        return ca.vertcat(*[tau[k] if limits[k] is None else ca.fmin(ca.fmax(tau[k], -limits[k]), limits[k])
                            for k in range(n)])

    main = _LoopSX(spec.control, G, e, de, part(x, main_name), part(started, main_name), ts)
    gains[main_name] = list(main.g)
    if mode is Mode.COUPLED_CONTROL:
        lam = spec.coupling.lam
        Tinv = np.linalg.inv(T)
        sync = _LoopSX(spec.sync, T, e, de, part(x, "sync"), part(started, "sync"), ts)
        gains["sync"] = list(sync.g)
        sync_acc = structure.apply(lam * Tinv, sync.f)                 # lambda T^-1 f_s, an acceleration
        tau = saturate(A * (en * main.f) + A * sync_acc + tauhat)
        f_main_applied = (tau - tauhat) / A - sync_acc          # saturation is charged to the tracking loop
        if spec.coupling.formulation == "paper":
            # (35) as printed: each observer fed its own loop's output. The split of the equivalent
            # control between the two integrating loops is then unobservable: n neutral modes.
            xn = [main.next_state(f_main_applied), sync.next_state(sync.f)]
        else:
            # neutral_free: the tracking observer is fed the whole applied acceleration, so its estimate
            # is the true equivalent control of e (unique); the sync observer, fed f_s, keeps the
            # integral action. One equilibrium, f_eq compensated once, redundancy kept.
            xn = [main.next_state((tau - tauhat) / A), sync.next_state(sync.f)]
    elif task:
        # e_z'' = G J A^-1 tau_con + G dJ/dt dq - ...: f_z = G J A^-1 tau_con + G dJ/dt dq
        tau = saturate(en * (A * ca.solve(GJ, main.f - GJdq)) + tauhat)
        f_applied = GJ @ ((tau - tauhat) / A) + GJdq
        xn = [main.next_state(f_applied)]
    else:
        M = np.diag(a) @ G_inv                                  # tau_con = A_n G^-1 f_z
        tau = saturate(en * structure.apply(M, main.f) + tauhat)
        f_applied = structure.apply(G @ np.diag(1.0 / a), tau - tauhat)
        xn = [main.next_state(f_applied)]
    if spec.dob_gain:
        gd = ca.DM(gains["dob"])
        xn.insert(0, xid + ts * gd * (tau - xid + gd * A * dq))
    loops = [main] + ([sync] if mode is Mode.COUPLED_CONTROL else [])
    check = unsaturated[0] + sum(ca.sum1(loop.sigma) for loop in loops)
    args, names = [x, started, en, q, dq, ref, dref], ["x", "started", "en", "q", "dq", "ref", "dref"]
    step = ca.Function("step", args, [tau, ca.vertcat(*xn)], names, ["tau", "x_next"])
    outs, out_names = [tau, ca.vertcat(*xn), check], ["tau", "xn", "chk"]
    if task:
        outs.append(gate)
        out_names.append("gate")                # [axes outside the domain, J's regularity ratio]
    law = ca.Function("law", args, outs, names, out_names)
    kernel = cemit.emit(law, names, out_names, spec.real, ctype=f"{spec.name}_real", check="chk") if emit_c else None
    return Design(spec=spec, T=T, S=S, Omega=Omega, G=G, G_inv=G_inv, regularity=tuple(regs),
                  omega_singular_scales=scales, blocks=tuple(blocks), n_states=nx,
                  reenable_block="tracking" if main_name == "tracking" and not task else None, step=step,
                  kernel=kernel,
                  gains=gains, h=ca.Function("h", [q], [h]), task_check=task_check, operating_point=op_point)
