"""The controlled error of the law: e = h(q) - ref and its rate, with, in the task modes, G(q) = G J(q),
G dJ/dt dq and the domain gate, J's regularity checked over the domain (law.py builds the step on it)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import SpecError
from ..spec.model import Spec
from . import taskspace
from .matrices import COND_HARD


@dataclass(frozen=True)
class Error:
    """The controlled error e = h(q) - ref and its rate; for the task modes G J(q), G dJ/dt dq and the
    domain gate, with J's regularity over the domain."""
    h: ca.SX
    e: ca.SX
    de: ca.SX
    GJ: ca.SX | None = None
    GJdq: ca.SX | None = None
    gate: ca.SX | None = None
    task_check: taskspace.TaskCheck | None = None
    operating_point: tuple[float, ...] = ()


def configuration_error(inp, n: int) -> "Error":
    """e = q - ref, de = dq - dref: the configuration modes (h the identity)."""
    e = inp.q - inp.ref                   # formed first: in float it is exact near the reference
    de = inp.dq - inp.dref
    return Error(h=inp.q, e=e, de=de, operating_point=tuple([0.0] * n))


def _check_start_in_domain(spec: Spec) -> None:
    """Refuse an initial position outside task.domain (the simulated plant starts there)."""
    for ax, (lo, hi), q0 in zip(spec.axes, spec.task.domain, spec.simulation.initial_position):
        if not lo <= q0 <= hi:
            raise SpecError(f"must lie inside task.domain: {ax.name} = {q0:g} is outside [{lo:g}, {hi:g}] "
                            "(the simulated plant starts there)", path="simulation.initial_position",
                            line=spec.line_of("simulation.initial_position"), source=spec.source)


def _domain_gate(spec: Spec, q: ca.SX, J: ca.SX, task_check: taskspace.TaskCheck) -> ca.SX:
    """[axes outside the domain, J's regularity ratio (1 for a constant J)], for the wrapper to test."""
    return ca.vertcat(sum(ca.if_else(ca.logic_or(q[k] < lo, q[k] > hi), 1, 0)
                          for k, lo, hi in taskspace.finite_domain(spec)) if taskspace.finite_domain(spec)
                      else ca.DM(0), taskspace.regularity_ratio(J) if not task_check.linear else ca.DM(1))


def task_error(spec: Spec, inp, G: np.ndarray, check_domain: bool) -> "Error":
    """e = h(q) - ref, de = J dq - dref, with G(q) = G J(q), G dJ/dt dq and J checked over the domain."""
    q, dq = inp.q, inp.dq
    h = taskspace.build(spec, q)
    J = ca.jacobian(h, q)
    task_check = taskspace.check_domain(spec, q, J, COND_HARD[spec.real], grid=check_domain)
    _check_start_in_domain(spec)
    op_point = tuple(float(v) for v in taskspace.operating_point(spec))
    Jdq = ca.jacobian(J @ dq, q) @ dq                     # dJ/dt dq, by AD
    e, de = h - inp.ref, J @ dq - inp.dref
    GJ = ca.DM(G) @ J                                      # G(q) = G J(q)
    GJdq = ca.DM(G) @ Jdq
    gate = _domain_gate(spec, q, J, task_check)
    return Error(h, e, de, GJ, GJdq, gate, task_check, op_point)
