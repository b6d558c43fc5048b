"""The validation plant's rigid-body dynamics (`simulation.plant.dynamics`): M(q) q'' + C(q, dq) dq + g(q)
= f, with f the torque less friction and load, per axis as in the decoupled plant.

From the spec's M(q) and V(q) (the task language, `expr.parse`) CasADi's automatic differentiation gives
(docs/derivation.md, "Rigid-body dynamics"; w = dq)

    C(q, w) w = (dM/dt) w - 1/2 d/dq (w^T M w),   (dM/dt) w = d(M w)/dq w  (w held),
    g(q)      = dV/dq,

which is sum_jk Gamma_ijk w_j w_k with the Christoffel symbols of the first kind of M. M is used through
its symmetric part (M + M^T) / 2 (the kinetic energy sees nothing else), once `check` has shown that M
is symmetric: symbolically, or else at every point of the grid to 1e-9 of its largest entry. `check`
also shows that M is positive definite over task.domain: on a grid of about 20000 points, then by a
local search from the grid's five worst points (smallest eigenvalue / largest), as taskspace.check_domain
does for J; every refusal is a SpecError naming the key and the point.

The simulation's C (`kernel`, templates/sim_dynamics.c.j2) is
`static void dynamics(const double q[N], const double w[N], double M[N * N], double bias[N])`,
M row-major and bias = C(q, w) w + g(q), straight-line code from `cemit.emit` in double, and
`static int dynamics_accel(q, w, f, acc)`: acc = M^-1 (f - bias) by a Cholesky factorization.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from ..errors import SpecError
from ..spec.dynamics import PATH, Dynamics
from . import cemit, expr, taskspace

GRID_POINTS = 20000
PD_RATIO = 1e-12       # smallest eigenvalue / largest at or below this: M is not (numerically) positive definite
SYMMETRY_TOL = 1e-9    # |M_ij - M_ji| above this x the largest |M_kl| at that point: not symmetric
REFINE_POINTS = 5

LineOf = Callable[[str], "int | None"]


@dataclass(frozen=True)
class DynamicsModel:
    q: ca.SX                   # n x 1, the positions
    w: ca.SX                   # n x 1, the velocities
    M: ca.SX                   # n x n, the symmetric part of the spec's M(q)
    M_raw: ca.SX               # n x n, as written (checked for symmetry)
    Cdq: ca.SX                 # n x 1, C(q, w) w
    g: ca.SX                   # n x 1, dV/dq
    V: ca.SX                   # 1 x 1
    function: ca.Function      # (q, w) -> (M, Cdq, g)
    energy: ca.Function        # (q, w) -> (kinetic 1/2 w^T M w, potential V)
    symmetric: bool = False    # M_ji is M_ij for every pair, symbolically


@dataclass(frozen=True)
class DynamicsCheck:
    eig_min: float             # smallest eigenvalue of M found on the domain (grid and refinement)
    eig_min_at: tuple[float, ...]
    cond_max: float            # largest condition number of M on the grid (largest / smallest eigenvalue)
    grid_points: int
    symmetry: str              # how symmetry was shown: "symbolic" or "numeric (largest asymmetry ...)"


@dataclass(frozen=True)
class DynamicsDesign:
    model: DynamicsModel
    check: DynamicsCheck
    kernel: cemit.Kernel       # the body of dynamics(q, w, M, bias), for templates/sim_dynamics.c.j2


def build(dyn: Dynamics, names: list[str], line_of: LineOf | None = None, source: str = "") -> DynamicsModel:
    """Parse M(q) and V(q) over the axis `names` and derive C(q, w) w and g(q) by AD."""
    n = len(names)
    line_of = line_of or (lambda path: None)
    q, w = ca.SX.sym("q", n), ca.SX.sym("w", n)
    symbols = {name: q[k] for k, name in enumerate(names)}
    constants = dict(dyn.constants)

    def parse(text: str, path: str) -> ca.SX:
        return expr.parse(text, symbols, constants, path, line=line_of(path), source=source)

    M_raw = ca.SX(n, n)
    for i, row in enumerate(dyn.mass_matrix):
        for j, text in enumerate(row):
            M_raw[i, j] = parse(text, f"{PATH}.mass_matrix[{i}][{j}]")
    V = parse(dyn.potential, f"{PATH}.potential")
    M, proved = _symmetric_part(M_raw)
    Mw = ca.mtimes(M, w)
    kinetic = 0.5 * ca.dot(w, Mw)
    # Lagrange: d/dt (dT/dw) - dT/dq + dV/dq = f, dT/dw = M w, d/dt (M w) = M q'' + d(M w)/dq w
    Cdq = ca.mtimes(ca.jacobian(Mw, q), w) - ca.gradient(kinetic, q)
    g = ca.gradient(V, q) if not V.is_zero() else ca.SX(n, 1)
    function = ca.Function("rigid_body", [q, w], [ca.densify(M), ca.densify(Cdq), ca.densify(g)], ["q", "w"],
                           ["M", "Cdq", "g"])
    energy = ca.Function("rigid_body_energy", [q, w], [kinetic, V], ["q", "w"], ["T", "V"])
    return DynamicsModel(q, w, M, M_raw, Cdq, g, V, function, energy, proved)


def _symmetric_part(M_raw: ca.SX) -> tuple[ca.SX, bool]:
    """(M + M^T) / 2, taking an entry as it is where M_ji is structurally the same expression as M_ij
    (no duplicate work in the C); and whether that held for every pair (symmetry proved symbolically)."""
    n = M_raw.shape[0]
    M, proved = ca.SX(n, n), True
    for i in range(n):
        M[i, i] = M_raw[i, i]
        for j in range(i + 1, n):
            a, b = M_raw[i, j], M_raw[j, i]
            same = ca.is_equal(a, b, 64) or ca.simplify(a - b).is_zero()
            M[i, j] = M[j, i] = a if same else 0.5 * (a + b)
            proved = proved and bool(same)
    return M, proved


def kernel(model: DynamicsModel) -> cemit.Kernel:
    """Straight-line C (double) of (q, w) -> (M row-major, bias = C w + g)."""
    n = model.q.shape[0]
    flat = ca.reshape(model.M.T, n * n, 1)          # column-major reshape of M^T: M row by row
    fun = ca.Function("sim_dynamics", [model.q, model.w], [ca.densify(flat), ca.densify(model.Cdq + model.g)])
    return cemit.emit(fun, ["q", "w"], ["M", "bias"], "double", "double", prefix="d")


def _where(names: list[str], point) -> str:
    return ", ".join(f"{nm} = {v:.6g}" for nm, v in zip(names, point))


def _grid(domain, grid: bool) -> np.ndarray:
    """(n, N): about GRID_POINTS points over the box (its centre only with grid=False)."""
    per_axis = max(3, int(GRID_POINTS ** (1.0 / len(domain)))) if grid else 1
    axes = [np.linspace(lo, hi, per_axis) if grid else np.array([(lo + hi) / 2]) for lo, hi in domain]
    return np.array(list(itertools.product(*axes))).T


def _symmetry(model: DynamicsModel, Ms: np.ndarray, points: np.ndarray, names, fail) -> str:
    """'symbolic' if M - M^T simplifies to zero, else the largest relative asymmetry on the grid
    (refused above SYMMETRY_TOL)."""
    n = Ms.shape[-1]
    if model.symmetric:
        return "symbolic"
    asym = np.abs(Ms - Ms.transpose(0, 2, 1))                          # (N, n, n)
    scale = np.max(np.abs(Ms), axis=(1, 2))
    rel = np.max(asym, axis=(1, 2)) / np.where(scale > 0, scale, 1.0)
    worst = int(np.argmax(rel))
    if rel[worst] > SYMMETRY_TOL:
        i, j = np.unravel_index(int(np.argmax(asym[worst])), (n, n))
        i, j = min(i, j), max(i, j)
        raise fail(f"{PATH}.mass_matrix[{i}][{j}]",
                   f"M(q) is not symmetric: M[{i}][{j}] = {Ms[worst, i, j]:.6g} but M[{j}][{i}] = "
                   f"{Ms[worst, j, i]:.6g} at {_where(names, points[:, worst])}; a mass matrix is symmetric")
    return f"numeric (largest asymmetry {rel[worst]:.2g} of the largest entry)"


def _ratio(mfun: ca.Function, point: np.ndarray) -> tuple[float, float]:
    """(smallest eigenvalue / largest, smallest eigenvalue) of M at `point`; (-inf, nan) if not finite."""
    M = np.array(mfun(point))
    if not np.all(np.isfinite(M)):
        return -np.inf, np.nan
    eig = np.linalg.eigvalsh(M)
    return eig[0] / max(abs(eig[-1]), np.finfo(float).tiny), eig[0]


def _refine(mfun: ca.Function, q0: np.ndarray, lo: np.ndarray, hi: np.ndarray, steps: int = 60):
    """Pattern search for the smallest eigenvalue ratio near q0 inside the box."""
    best, value = taskspace.pattern_search(lambda q: _ratio(mfun, q)[0], q0, lo, hi, steps,
                                           lambda v: v <= PD_RATIO)
    return best, value, _ratio(mfun, best)[1]


def _not_pd(names, point, eig_min: float, eig_max: float, between: bool) -> str:
    found = " (found between grid points)" if between else ""
    tail = "" if eig_min <= 0 else f", below {PD_RATIO:g} x the largest, {eig_max:.3g}"
    return (f"not positive definite at {_where(names, point)}{found} (smallest eigenvalue {eig_min:.3g}{tail}); "
            "a mass matrix is positive definite wherever the machine may be: check the expressions and constants")


def check(model: DynamicsModel, names: list[str], domain, line_of: LineOf | None = None, source: str = "",
          grid: bool = True) -> DynamicsCheck:
    """M symmetric and positive definite, and M, C w and g finite, over the box `domain` ((low, high) per
    axis); raises SpecError naming the key and the point. grid=False: at the domain's centre only."""
    line_of = line_of or (lambda path: None)

    def fail(path: str, message: str) -> SpecError:
        return SpecError(message, path=path, line=line_of(path), source=source)

    n = len(names)
    points = _grid(domain, grid)
    N = points.shape[1]
    with np.errstate(all="ignore"):
        out = [np.array(v) for v in model.function.map(N)(points, np.ones((n, N)))]
        Mraw = np.array(ca.Function("m_raw", [model.q], [model.M_raw]).map(N)(points))
    Ms = out[0].reshape(n, N, n).transpose(1, 0, 2)                  # Ms[i] = M(points[:, i])
    Mraw = Mraw.reshape(n, N, n).transpose(1, 0, 2)
    for ok, path, what in ((np.all(np.isfinite(Mraw), axis=(1, 2)), "mass_matrix", "M(q)"),
                           (np.all(np.isfinite(out[1]), axis=0), "mass_matrix", "dM/dq (in C(q, dq) dq)"),
                           (np.all(np.isfinite(out[2]), axis=0), "potential", "g(q) = dV/dq")):
        if not np.all(ok):
            at = _where(names, points[:, int(np.flatnonzero(~ok)[0])])
            raise fail(f"{PATH}.{path}", f"{what} is not finite at {at}; shrink task.domain or change the expression")
    symmetry = _symmetry(model, Mraw, points, names, fail)
    eig = np.linalg.eigvalsh(Ms)                                         # (N, n), ascending
    ratio = eig[:, 0] / np.maximum(np.abs(eig[:, -1]), np.finfo(float).tiny)
    worst = int(np.argmin(ratio))
    if ratio[worst] <= PD_RATIO:
        raise fail(f"{PATH}.mass_matrix", _not_pd(names, points[:, worst], eig[worst, 0], eig[worst, -1], False))
    eig_min, eig_at = float(np.min(eig[:, 0])), points[:, int(np.argmin(eig[:, 0]))]
    if grid:
        mfun = ca.Function("m_sym", [model.q], [model.M])
        lo, hi = np.array([d[0] for d in domain], float), np.array([d[1] for d in domain], float)
        for i in np.argsort(ratio)[:REFINE_POINTS]:
            q_min, r_min, e_min = _refine(mfun, points[:, i].astype(float), lo, hi)
            if not np.isfinite(e_min):
                raise fail(f"{PATH}.mass_matrix", f"M(q) is not finite at {_where(names, q_min)} (found between "
                                                  "grid points); shrink task.domain or change the expression")
            if not r_min > PD_RATIO:
                e_max = float(np.linalg.eigvalsh(np.array(mfun(q_min)))[-1])
                raise fail(f"{PATH}.mass_matrix", _not_pd(names, q_min, e_min, e_max, True))
            if e_min < eig_min:
                eig_min, eig_at = float(e_min), q_min
    cond = float(np.max(eig[:, -1] / eig[:, 0]))
    return DynamicsCheck(eig_min, tuple(float(v) for v in eig_at), cond, N, symmetry)


def design(dyn: Dynamics, names: list[str], domain, line_of: LineOf | None = None, source: str = "",
           grid: bool = True) -> DynamicsDesign:
    """Everything the simulation needs from the section: the model, its check over the domain, the C."""
    model = build(dyn, names, line_of, source)
    return DynamicsDesign(model, check(model, names, domain, line_of, source, grid), kernel(model))


def linearization(model: DynamicsModel, q0) -> tuple[np.ndarray, np.ndarray]:
    """(M(q0), dg/dq(q0)): the plant linearized about rest at q0, M0 dq'' + K0 dq = dtau (C(q, w) w is
    quadratic in w, so it has no linear part at rest). K0 is the gravity's stiffness, symmetric (a Hessian)."""
    K = ca.Function("gravity_stiffness", [model.q], [ca.densify(ca.jacobian(model.g, model.q))])
    q0 = np.asarray(q0, dtype=float)
    return np.array(model.function(q0, np.zeros_like(q0))[0]), np.array(K(q0))


def from_spec(spec, grid: bool = True) -> DynamicsDesign | None:
    """`design` for a loaded spec whose plant carries `dynamics` (None when it does not)."""
    dyn = getattr(spec.simulation.plant, "dynamics", None)
    if dyn is None:
        return None
    return design(dyn, [ax.name for ax in spec.axes], spec.task.domain, spec.line_of, spec.source, grid)


def sim_context(dd: DynamicsDesign | None) -> dict:
    """The keys templates/sim_dynamics.c.j2 reads (and sim.c.j2's `{% if dynamics %}`)."""
    if dd is None:
        return {"dynamics": False}
    return {"dynamics": dd.kernel}        # as emit/codegen.py gives it: body, operations and calls
