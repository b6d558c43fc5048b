"""The design stage: the whole control step as a CasADi function, from the checked matrices (`matrices`).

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
With `discretization: implicit` (sliding law) fhat and the observer update are psi.ImplicitLoop's, and Psi
solves the one-step prediction of sigma (docs/derivation.md, "Implicit sliding mode").
Until a state has `started` (its first step after init or re-enable) its estimate is taken as zero
and its observer state set to match: a bumpless start.

With a `sensors` section the velocity estimator (estimator.py) runs before the law: `Design.step_counts`
is the two composed, fed the measured position and its change; with an `observer` estimator and no
disturbance_observer, its disturbance estimate is the law's tauhat (an input, `dist`, zero in `step`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..emit.ctext import ConstantRangeError
from ..errors import SpecError
from ..spec.model import Loop, Mode, Spec, TASK_MODES
from . import dynamics as _dynamics
from . import cemit, controlerror, estimator, loops, psi, rolled, staged, structure, supervisor, taskspace
from .matrices import COND_HARD, COND_WARN, Matrices, Regularity, coupling_matrices, regularity, singular_scales

__all__ = ["COND_HARD", "COND_WARN", "Design", "Regularity", "StateBlock", "design", "injection_gain",
           "regularity", "singular_scales"]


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
    n_law_states: int = 0                      # the law's states x[0..n_law_states-1]; the estimator's follow
    estimator: estimator.Estimator | None = field(repr=False, default=None)   # the sensors' estimator
    # the count path (sensors): (x, started, en, y, dy, ref, dref) -> (tau, x_next), x the whole state, y the
    # measured position and dy its change since the last step (both in the axis's unit)
    step_counts: ca.Function | None = field(repr=False, default=None)
    estimator_kernel: cemit.Kernel | None = field(repr=False, default=None)   # reads xe, y, dy
    gains: dict = field(repr=False, default_factory=dict)   # discrete observer gains, for reports
    casadi_version: str = ca.__version__
    h: ca.Function | None = field(repr=False, default=None)  # q -> h(q) (task modes; else the identity)
    task_check: taskspace.TaskCheck | None = None              # J's regularity over the domain
    operating_point: tuple[float, ...] = ()                    # q where the certificate linearizes
    supervisor: supervisor.Supervisor | None = field(repr=False, default=None)   # the `supervision` section's,
    supervisor_kernel: cemit.Kernel | None = field(repr=False, default=None)     # its C; and supervisor.compose's
    supervised: ca.Function | None = field(repr=False, default=None)             # step and step_counts with it
    supervised_counts: ca.Function | None = field(repr=False, default=None)
    dynamics: _dynamics.DynamicsDesign | None = field(repr=False, default=None)   # simulation.plant.dynamics

    @property
    def is_task(self) -> bool:
        return self.task_check is not None


def injection_gain(l: float, ts: float) -> float:
    """Observer injection gain whose discrete pole is exp(-l Ts)."""
    return -math.expm1(-l * ts) / ts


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
        self.implicit = None
        if loop.law.discretization == psi.IMPLICIT:        # fhat = the known part + the observed residual
            self.implicit = psi.ImplicitLoop(loop, self.g, self.sigma, structure.apply(M, de), xi, started, ts)
            self.fhat, self.xi, self.f, self.g = self.implicit.fhat, self.implicit.xi, self.implicit.f, self.implicit.g
            return
        g_sigma = ca.DM(self.g) * self.sigma
        self.fhat = ca.vertcat(*[ca.if_else(started[k], xi[k] - g_sigma[k], 0) for k in range(n)])
        self.xi = self.fhat + g_sigma
        self.f = self.fhat - ca.vertcat(*[psi.explicit(loop.law, self.sigma, k) for k in range(n)])

    def next_state(self, f_applied):
        """Observer update, fed the f actually applied."""
        if self.implicit is not None:
            return self.implicit.next_state(f_applied)
        g = ca.DM(self.g)
        return self.xi + self.ts * g * (f_applied - self.xi + g * self.sigma)


# the task modes are the configuration modes on e_h = h(q) - h_ref, with G(q) = G J(q)
_CONFIGURATION_MODE = {Mode.TASK: Mode.TRACKING, Mode.TASK_SYNC: Mode.SYNC,
                       Mode.TASK_COUPLED_ERROR: Mode.COUPLED_ERROR}
_INPUT_NAMES = ("x", "started", "en", "q", "dq", "ref", "dref")
_ESTIMATOR_NAMES = (("xe", "y", "dy"), ("qh", "wh", "dh", "xen"))    # the estimator kernel's arrays


def _state_blocks(spec: Spec, mode: Mode) -> tuple[list[StateBlock], str]:
    """The layout of the observer states (dob, the main loop, sync) and the main loop's block name."""
    blocks: list[StateBlock] = []

    def block(name: str, what: str) -> None:
        """Append a block of n states after the ones laid out so far."""
        blocks.append(StateBlock(name, sum(x.size for x in blocks), spec.n, what))

    if spec.dob_gain:
        block("dob", "disturbance observer states xi_d (estimate tauhat = xi_d - g_d a w)")
    main_name = {Mode.TRACKING: "tracking", Mode.COUPLED_CONTROL: "tracking"}.get(mode, "coupled")
    block(main_name, "equivalent-control observer states of the loop on e_z = G e (fhat = xi - g sigma)")
    if mode is Mode.COUPLED_CONTROL:
        block("sync", "equivalent-control observer states of the sync loop on e_s = T e")
    return blocks, main_name


class _Inputs:
    """The step's symbolic inputs x, started, en, q, dq, ref, dref; x and started cut by state block."""

    def __init__(self, n: int, blocks: list[StateBlock], dist: bool = False):
        """The symbols, for n axes and this state layout; with `dist`, the disturbance estimate is an
        input too (the sensors' observer estimates it)."""
        self.blocks = {b.name: b for b in blocks}
        nx = sum(b.size for b in blocks)
        self.x = ca.SX.sym("x", nx)
        self.started = ca.SX.sym("started", nx)
        self.en = ca.SX.sym("en", n)
        self.q, self.dq, self.ref, self.dref = (ca.SX.sym(s, n) for s in ("q", "dq", "ref", "dref"))
        self.dist = ca.SX.sym("dist", n) if dist else None

    def state(self, name: str) -> tuple[ca.SX, ca.SX]:
        """The block's observer states and their `started` flags."""
        b = self.blocks[name]
        return self.x[b.offset:b.offset + b.size], self.started[b.offset:b.offset + b.size]

    @property
    def args(self) -> list[ca.SX]:
        """The inputs in the step's argument order (`_INPUT_NAMES`)."""
        return [self.x, self.started, self.en, self.q, self.dq, self.ref, self.dref]

    @property
    def names(self) -> list[str]:
        """The C names of the law kernel's inputs: `_INPUT_NAMES`, then dist if it is an input."""
        return list(_INPUT_NAMES) + (["dist"] if self.dist is not None else [])

    @property
    def law_args(self) -> list[ca.SX]:
        """The law's inputs: `args`, then dist if it is one."""
        return self.args + ([self.dist] if self.dist is not None else [])


def _disturbance_estimate(spec: Spec, inp: _Inputs, A: ca.DM) -> tuple[ca.SX, ca.SX | None, list[float] | None]:
    """The disturbance observer's estimate tauhat, its state xi_d and discrete gains (zero, None, None
    without an observer)."""
    n, ts = spec.n, spec.sample_time
    if inp.dist is not None:             # the sensors' observer estimates the disturbance
        return inp.dist, None, None
    if not spec.dob_gain:
        return ca.DM.zeros(n), None, None
    gd = ca.DM([injection_gain(l, ts) for l in spec.dob_gain])
    gains = [float(v) for v in np.array(gd).ravel()]
    gaw = gd * A * inp.dq
    x, started = inp.state("dob")
    tauhat = ca.vertcat(*[ca.if_else(started[k], x[k] - gaw[k], 0) for k in range(n)])
    return tauhat, tauhat + gaw, gains


def _disturbance_update(spec: Spec, inp: _Inputs, A: ca.DM, xid, gains: list[float], tau) -> ca.SX:
    """xi_d' = xi_d + Ts g_d (tau - xi_d + g_d a w): the observer fed the applied torque."""
    gd = ca.DM(gains)
    return xid + spec.sample_time * gd * (tau - xid + gd * A * inp.dq)


def _saturate(tau, limits: list) -> tuple[ca.SX, ca.SX]:
    """tau clipped to the torque limits, and tau unclipped: what saturation (and sign()) could hide a NaN
    or infinity in, checked by the wrapper (`_check`)."""
    return ca.vertcat(*[tau[k] if limits[k] is None else ca.fmin(ca.fmax(tau[k], -limits[k]), limits[k])
                        for k in range(len(limits))]), tau


def _check(unsaturated, loops: list) -> ca.SX:
    """chk, the sum of the unsaturated torques and of every sigma: finite exactly when they all are."""
    builder = staged.active()
    if builder is not None:                       # staged: one sum, in index order
        return builder.total(unsaturated + sum(loop.sigma for loop in loops))
    return ca.sum1(unsaturated) + sum(ca.sum1(loop.sigma) for loop in loops)


def _coupled_control_torque(spec: Spec, T: np.ndarray, main: _LoopSX, inp: _Inputs, err: controlerror.Error,
                            A: ca.DM, tauhat, limits: list) -> tuple[ca.SX, list[ca.SX], ca.SX, _LoopSX]:
    """tau = sat(A en f_q + A lambda T^-1 f_s + tauhat) and both observers' updates:
    (tau, x_next parts, the unsaturated torques, the sync loop)."""
    lam = spec.coupling.lam
    sync = _LoopSX(spec.sync, T, err.e, err.de, *inp.state("sync"), spec.sample_time)
    sync_acc = structure.apply_inverse(T, sync.f, lam)              # lambda T^-1 f_s, an acceleration
    tau, unsaturated = _saturate(A * (inp.en * main.f) + A * sync_acc + tauhat, limits)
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
    return tau, xn, unsaturated, sync


def _task_torque(main: _LoopSX, inp: _Inputs, err: controlerror.Error, A: ca.DM, tauhat,
                 limits: list) -> tuple[ca.SX, list[ca.SX], ca.SX]:
    """tau = sat(en A (G J)^-1 (f_z - G dJ/dt dq) + tauhat) and the observer update fed the applied f_z:
    (tau, x_next parts, the unsaturated torques)."""
    # e_z'' = G J A^-1 tau_con + G dJ/dt dq - ...: f_z = G J A^-1 tau_con + G dJ/dt dq
    tau, unsaturated = _saturate(inp.en * (A * ca.solve(err.GJ, main.f - err.GJdq)) + tauhat, limits)
    f_applied = err.GJ @ ((tau - tauhat) / A) + err.GJdq
    return tau, [main.next_state(f_applied)], unsaturated


def _configuration_torque(a: np.ndarray, mats: Matrices, main: _LoopSX, inp: _Inputs, tauhat,
                          limits: list) -> tuple[ca.SX, list[ca.SX], ca.SX]:
    """tau = sat(en A_n G^-1 f_z + tauhat) and the observer update fed the applied f_z:
    (tau, x_next parts, the unsaturated torques)."""
    tau_con = structure.apply_inverse(mats.G, main.f, a, mats.G_inv)      # A_n G^-1 f_z
    tau, unsaturated = _saturate(inp.en * tau_con + tauhat, limits)
    f_applied = structure.apply(mats.G, tau - tauhat, cols=1.0 / a)
    return tau, [main.next_state(f_applied)], unsaturated


def _law_sx(spec: Spec, mode: Mode, task: bool, mats: Matrices, main_name: str, inp: _Inputs,
            err: controlerror.Error) -> tuple[ca.SX, list[ca.SX], ca.SX, dict]:
    """tau, the next-state parts, chk and the discrete observer gains of the law on these inputs."""
    a = np.array([ax.inertia for ax in spec.axes])
    A = ca.DM(a)
    gains: dict = {}
    tauhat, xid, dob_gains = _disturbance_estimate(spec, inp, A)
    if dob_gains is not None:
        gains["dob"] = dob_gains
    limits = [ax.torque_limit for ax in spec.axes]
    main = _LoopSX(spec.control, mats.G, err.e, err.de, *inp.state(main_name), spec.sample_time)
    gains[main_name] = list(main.g)
    loops = [main]
    if mode is Mode.COUPLED_CONTROL:
        tau, xn, unsaturated, sync = _coupled_control_torque(spec, mats.T, main, inp, err, A, tauhat, limits)
        gains["sync"] = list(sync.g)
        loops.append(sync)
    elif task:
        tau, xn, unsaturated = _task_torque(main, inp, err, A, tauhat, limits)
    else:
        tau, xn, unsaturated = _configuration_torque(a, mats, main, inp, tauhat, limits)
    if spec.dob_gain:
        xn.insert(0, _disturbance_update(spec, inp, A, xid, gains["dob"], tau))
    return tau, xn, _check(unsaturated, loops), gains


def _laws(spec: Spec, mode: Mode, task: bool, mats: Matrices, main_name: str, inp: _Inputs,
          err: controlerror.Error) -> tuple:
    """`_law_sx`'s tau, next-state parts, chk and gains, and the template of the loops: built straight-line,
    or from staged.ROLL_FROM axes staged, tau, xn and chk then being the template's reference (rolled.py)."""
    if not staged.rolls(spec, task):
        return (*_law_sx(spec, mode, task, mats, main_name, inp, err), None)
    with staged.symbolic() as builder:
        tau, xn, check, gains = _law_sx(spec, mode, task, mats, main_name, inp, err)
    template = rolled.Template(inp.law_args, [tau, ca.vertcat(*xn), check], builder)
    tau, xn_all, check = template.reference(spec.n)
    return tau, [xn_all], check, gains, template


def _functions(inp: _Inputs, tau, xn: list, check, gate) -> tuple[ca.Function, ca.Function, list[str]]:
    """`step` (x, started, en, q, dq, ref, dref) -> (tau, x_next), and `law`, the same (with dist where it
    is an input) and the wrapper's finiteness check `chk` (and the task modes' `gate`), with law's output
    names. `step` is the law with dist = 0: <name>_step, which runs no estimator."""
    outs, out_names = [tau, ca.vertcat(*xn), check], ["tau", "xn", "chk"]
    if gate is not None:
        outs.append(gate)
        out_names.append("gate")                # [axes outside the domain, J's regularity ratio]
    law = ca.Function("law", inp.law_args, outs, inp.names, out_names)
    args = inp.args
    called = law(*args, *([ca.DM.zeros(inp.dist.shape[0])] if inp.dist is not None else []))
    step = ca.Function("step", args, called[:2], list(_INPUT_NAMES), ["tau", "x_next"])
    return step, law, out_names


def _kernel(spec: Spec, law: ca.Function, out_names: list[str], in_names: list[str],
            template: rolled.Template | None = None) -> cemit.Kernel:
    """The step as C statements: loops from the template when it rolls, else straight-line code. A
    constant the real type cannot hold is the spec's to fix (exit 2)."""
    ctype, check = f"{spec.name}_real", "chk" if "chk" in out_names else None
    try:
        kernel = None
        if template is not None:
            carried = cemit.carried_names(law, in_names, out_names, check, spec.real)
            kernel = loops.emit(template, in_names, out_names, spec.n, spec.real, ctype, carried)
        return kernel or cemit.emit(law, in_names, out_names, spec.real, ctype=ctype, check=check)
    except ConstantRangeError as exc:
        raise SpecError(f"a constant the control law computes from the spec's gains and matrices: {exc}; "
                        "bring the gains, sample time and matrix entries closer to 1 (or use real: double)",
                        path="real", line=spec.line_of("real"), source=spec.source) from None


def design(spec: Spec, emit_c: bool = True, check_domain: bool = True) -> Design:
    """Check the spec's matrices and derive the control step (and its C text, unless emit_c is False)."""
    task = spec.coupling.mode in TASK_MODES
    psi.check_implicit(spec)
    mode = _CONFIGURATION_MODE.get(spec.coupling.mode, spec.coupling.mode)
    mats = coupling_matrices(spec, mode)
    blocks, main_name = _state_blocks(spec, mode)
    est = estimator.build(spec) if spec.sensors else None
    inp = _Inputs(spec.n, blocks, dist=bool(est and est.compensates))
    err = (controlerror.task_error(spec, inp, mats.G, check_domain) if task
           else controlerror.configuration_error(inp, spec.n))
    tau, xn, check, gains, template = _laws(spec, mode, task, mats, main_name, inp, err)
    h_fun = ca.Function("h", [inp.q], [err.h])
    sup = supervisor.build(spec, h_fun) if spec.supervision else None
    with rolled.as_built(template):       # a staged law's compositions keep its operations as they are
        step, law, out_names = _functions(inp, tau, xn, check, err.gate)
    kernel = _kernel(spec, law, out_names, inp.names, template) if emit_c else None
    n_law = sum(b.size for b in blocks)
    step_counts = est_kernel = None
    if est is not None:
        offsets = np.cumsum([n_law] + [size for _, size, _ in estimator.layout(est, spec.n)])
        blocks += [StateBlock(name, int(at), size, what)
                   for (name, size, what), at in zip(estimator.layout(est, spec.n), offsets)]
        with rolled.as_built(template):
            step_counts = estimator.count_path(est, law, n_law, spec.n)
        gains.update(est.gains)
        if emit_c:
            est_kernel = _kernel(spec, est.function, list(_ESTIMATOR_NAMES[1]), list(_ESTIMATOR_NAMES[0]),
                                 rolled.Template.of(est.function) if staged.rolls(spec, task) else None)
    supervised = supervised_counts = sup_kernel = None
    if sup is not None:
        with rolled.as_built(template):
            supervised = supervisor.compose(spec, law, sup, None, n_law)
            supervised_counts = supervisor.compose(spec, law, sup, est, n_law) if est is not None else None
        sup_kernel = _kernel(spec, sup.function, list(supervisor.OUT_NAMES), list(supervisor.NAMES)) if emit_c else None
    return Design(spec=spec, T=mats.T, S=mats.S, Omega=mats.Omega, G=mats.G, G_inv=mats.G_inv,
                  regularity=mats.regularity, omega_singular_scales=mats.scales, blocks=tuple(blocks),
                  n_states=sum(b.size for b in blocks), n_law_states=n_law, estimator=est,
                  step_counts=step_counts, estimator_kernel=est_kernel,
                  reenable_block="tracking" if main_name == "tracking" and not task else None, step=step,
                  kernel=kernel, gains=gains, h=h_fun, task_check=err.task_check,
                  operating_point=err.operating_point, supervisor=sup, supervisor_kernel=sup_kernel,
                  supervised=supervised, supervised_counts=supervised_counts,
                  dynamics=_dynamics.from_spec(spec, grid=check_domain))

