"""The task modes' h(q): its SX expression, its Jacobian by AD, and J's regularity on the domain.

J must be regular wherever the machine may be: `check_domain` evaluates it on a grid over the
declared domain (about 20000 points) and rejects the spec if J is singular at a grid point or if
det J changes sign between two neighbouring points (then, by continuity, J is singular between
them); a local search from the grid's worst points finds the singular points a grid steps over.
The generated step checks at run time that q is inside the domain and that J's regularity ratio
|det J| / (|J|_F / sqrt n)^n (1 for J = c I, 0 when singular) is above half its smallest value
found on the domain; otherwise it returns status 2.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import SpecError
from ..spec.model import Spec
from . import expr

GRID_POINTS = 20000


@dataclass(frozen=True)
class TaskCheck:
    worst_cond: float              # largest condition number of J on the grid
    worst_at: tuple[float, ...]    # where
    regularity_min: float          # run-time threshold on the regularity ratio (0: J is constant)
    grid_points: int
    linear: bool                   # h = matrix q
    proof: str = ""                # what was proved symbolically about det J, if anything


def build(spec: Spec, q: ca.SX) -> ca.SX:
    """h(q) as an SX column."""
    task = spec.task
    if task.matrix is not None:
        return ca.DM(np.array(task.matrix, dtype=float)) @ q
    symbols = {ax.name: q[k] for k, ax in enumerate(spec.axes)}
    constants = dict(task.constants)
    parts = [expr.parse(text, symbols, constants, f"task.h[{i}]", line=spec.line_of(f"task.h[{i}]"),
                        source=spec.source) for i, text in enumerate(task.h)]
    return ca.vertcat(*parts)


def regularity_ratio(J: ca.SX) -> ca.SX:
    """r = |det J| / (|J|_F / sqrt(n))^n: 1 for J = c I, 0 when singular, and within
    1/cond^n <= r <= n^(n/2) / cond of the inverse condition number (so r -> 0 iff cond -> inf)."""
    n = J.shape[0]
    scale = ca.sqrt(ca.sumsqr(J) / n)
    return ca.fabs(ca.det(J)) / scale ** n


def _ratio_numeric(Js: np.ndarray) -> np.ndarray:
    n = Js.shape[-1]
    with np.errstate(all="ignore"):
        scale = np.sqrt(np.sum(Js * Js, axis=(-2, -1)) / n)
        return np.abs(np.linalg.det(Js)) / scale ** n


def _error(spec: Spec, path: str, message: str) -> SpecError:
    return SpecError(message, path=path, line=spec.line_of(path), source=spec.source)


def _refine(jfun: ca.Function, q0: np.ndarray, lo: np.ndarray, hi: np.ndarray, steps: int = 60) -> tuple:
    """Pattern search for the smallest regularity ratio near q0 inside the box: it finds the
    singular points a grid steps over (a tangency, det J = 3 q^2, or a point where h is not
    differentiable), which a sign test of det J cannot see."""
    def r(q):
        J = np.array(jfun(q))
        return float(_ratio_numeric(J[None])[0]) if np.all(np.isfinite(J)) else 0.0
    return pattern_search(r, q0, lo, hi, steps, lambda v: v == 0.0)


def pattern_search(value_of, q0: np.ndarray, lo: np.ndarray, hi: np.ndarray, steps: int = 60,
                   low_enough=lambda v: False) -> tuple:
    """(point, value): a compass search for the smallest `value_of(q)` from q0 inside the box [lo, hi], steps of
    1/8 of the box halved whenever no axis move improves, until `low_enough(value)` or the step is at rounding."""
    best, value = q0.copy(), value_of(q0)
    step = (hi - lo) / 8
    for _ in range(steps):
        moved = False
        for k in range(len(q0)):
            for sign in (1.0, -1.0):
                trial = best.copy()
                trial[k] = min(hi[k], max(lo[k], trial[k] + sign * step[k]))
                v = value_of(trial)
                if v < value:
                    best, value, moved = trial, v, True
        if not moved:
            step = step / 2
        if low_enough(value) or np.all(step < 1e-12 * np.maximum(1.0, np.abs(best))):
            break
    return best, value


def check_domain(spec: Spec, q: ca.SX, J: ca.SX, hard_limit: float, grid: bool = True) -> TaskCheck:
    """Evaluate J on a grid over the domain and refine around its worst points; raise SpecError at a
    singular configuration. grid=False (a design variant of an already checked spec) evaluates J at
    the domain's centre only, so the run-time threshold is the centre's regularity, far above the domain's
    worst: such a design is for the linear analyses (certificate, screening), not to be simulated or built."""
    n = spec.n
    task = spec.task
    names = [ax.name for ax in spec.axes]
    jfun = ca.Function("task_jacobian", [q], [J])
    if task.matrix is not None:
        Jn = np.array(jfun(np.zeros(n)))
        sv = np.linalg.svd(Jn, compute_uv=False)
        if sv[-1] <= sv[0] * n * np.finfo(float).eps:
            raise _error(spec, "task.matrix", f"J = task.matrix is singular (smallest singular value {sv[-1]:.3g})")
        cond = float(sv[0] / sv[-1])
        if cond > hard_limit:
            raise _error(spec, "task.matrix", f"J = task.matrix is numerically singular: condition number "
                                              f"{cond:.3g} exceeds the hard limit {hard_limit:.0e}")
        return TaskCheck(cond, tuple([0.0] * n), 0.0, 1, True)
    per_axis = max(3, int(GRID_POINTS ** (1.0 / n))) if grid else 1
    axes = [np.linspace(lo, hi, per_axis) if grid else np.array([(lo + hi) / 2]) for lo, hi in task.domain]
    points = np.array(list(itertools.product(*axes))).T              # (n, N)
    N = points.shape[1]
    with np.errstate(all="ignore"):
        Js = np.array(jfun.map(N)(points)).reshape(n, N, n).transpose(1, 0, 2)   # Js[i] = J(points[:, i])
    where = lambda q: ", ".join(f"{nm} = {v:.6g}" for nm, v in zip(names, q))  # noqa: E731
    finite = np.all(np.isfinite(Js), axis=(1, 2))
    if not np.all(finite):
        i = int(np.flatnonzero(~finite)[0])
        raise _error(spec, "task.domain", f"J(q) is not finite at {where(points[:, i])} (h is not differentiable "
                                          "there); shrink the domain or change h")
    sv = np.linalg.svd(Js, compute_uv=False)                       # (N, n)
    with np.errstate(divide="ignore"):
        cond = np.where(sv[:, -1] > sv[:, 0] * n * np.finfo(float).eps, sv[:, 0] / sv[:, -1], np.inf)
    worst = int(np.argmax(cond))
    if not np.isfinite(cond[worst]) or cond[worst] > hard_limit:
        raise _error(spec, "task.domain", f"J(q) is singular in the domain at {where(points[:, worst])} (condition "
                                          f"number {cond[worst]:.3g}); shrink the domain or change h")
    det = np.linalg.det(Js).reshape([per_axis] * n)
    for k in range(n):
        a, b = np.take(det, range(per_axis - 1), axis=k), np.take(det, range(1, per_axis), axis=k)
        flips = np.argwhere(np.sign(a) != np.sign(b))
        if flips.size:
            idx = list(flips[0])
            lo = [axes[j][idx[j]] for j in range(n)]
            hi = list(lo)
            hi[k] = axes[k][idx[k] + 1]
            mid = ", ".join(f"{nm} = {(x + y) / 2:.6g}" for nm, x, y in zip(names, lo, hi))
            raise _error(spec, "task.domain", f"J(q) is singular in the domain: det J changes sign between grid "
                                              f"points, near {mid}; shrink the domain or change h")
    ratio = _ratio_numeric(Js)
    proof = ""
    det_sx = ca.simplify(ca.det(J))
    if det_sx.is_constant():
        value = float(ca.evalf(det_sx))
        if value == 0.0:
            raise _error(spec, "task.h", "det J(q) is identically zero: h is singular everywhere")
        proof = f"det J = {value:.6g} for every q (proved symbolically)"
    if grid:
        lo_b = np.array([d[0] for d in task.domain])
        hi_b = np.array([d[1] for d in task.domain])
        limit = n ** (n / 2) / hard_limit        # r below this: cond above the hard limit
        for i in np.argsort(ratio)[:5]:
            q_min, r_min = _refine(jfun, points[:, i].astype(float), lo_b, hi_b)
            if not r_min > limit:
                raise _error(spec, "task.domain", f"J(q) is singular in the domain near {where(q_min)} (found "
                                                  f"between grid points: regularity {r_min:.3g}); shrink the "
                                                  "domain or change h")
            ratio = np.append(ratio, r_min)
    return TaskCheck(float(cond[worst]), tuple(float(v) for v in points[:, worst]), 0.5 * float(np.min(ratio)), N,
                     False, proof)


def operating_point(spec: Spec) -> np.ndarray:
    """Where to linearize: the simulation's initial position if it lies in the domain, else its centre."""
    q0 = np.array(spec.simulation.initial_position or [0.0] * spec.n, dtype=float)
    lo = np.array([d[0] for d in spec.task.domain])
    hi = np.array([d[1] for d in spec.task.domain])
    if np.all((q0 >= lo) & (q0 <= hi)):
        return q0
    return np.where(np.isfinite(lo) & np.isfinite(hi), (lo + hi) / 2, np.clip(q0, lo, hi))


def finite_domain(spec: Spec) -> list[tuple[int, float, float]]:
    """(axis, low, high) for every axis with a declared bound."""
    return [(k, lo, hi) for k, (lo, hi) in enumerate(spec.task.domain) if not (math.isinf(lo) and math.isinf(hi))]
