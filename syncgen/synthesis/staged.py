"""The law for many axes, staged: per-axis arithmetic between the few products that mix the axes.

From ROLL_FROM axes the step is written as loops (`rolled`) instead of straight-line code. The law
is then built by the same code in law.py inside `symbolic()`, which changes what `structure.apply`
returns for a product that mixes the axes (a diagonal one stays per-axis arithmetic) and what
`total` returns. Each such product becomes *stages*: the mixing part alone (the Walsh-Hadamard
transform w = H u, the reversal u_r = u_(n-1-r), a matrix, the sum of chk) with its input vector
recorded and its output a fresh symbol. Around them the product is per-axis arithmetic in one
canonical form: the Hadamard family as u = dr v, w = H u, y_i = c0_i u_i + c1_i w_i + c2_i u_r +
c3_i w_r (r = n-1-i, the terms no row uses left out), with a coefficient that differs between rows
read from a table (`params`, a symbol vector with its values), so that every row is the same
expression. A matrix outside the family is a stage of its own: each row's dot product over its
non-zero entries, in column order. A dense matrix B whose inverse the law also applies (`solve`:
tau = A_n G^-1 f_z next to G (A_n^-1 tau), lambda T^-1 f_s next to T e) is held once, as its LU
factors: the solve is the two triangular substitutions, and every product with B is the two
triangular products, so one n x n table serves B and B^-1 at the same operation count.

What is left between the stages is, for a configuration-mode law, the same arithmetic for every
axis on other constants: `rolled` checks that and writes one loop body per segment. The design's
reference step is the same graph with the stages evaluated (`evaluate`, in the loops' operation
order) and the tables' values put in, so the loops and `Design.step` perform the same operations.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .lincomb import fwht, unify_magnitudes

ROLL_FROM = 32          # axes from which the emitter writes loops: below, straight-line code is faster and small
_DENSE_FILL = 0.5       # a matrix stage with more non-zero entries than this share loops over all of them


@dataclass(frozen=True)
class Factor:
    """The LU factors of a square matrix B by partial pivoting: row i of L U is row p[i] of B. `packed`
    holds L below the diagonal (its unit diagonal not stored) and U on and above it."""
    packed: np.ndarray
    p: tuple


def dense(M: np.ndarray) -> bool:
    """Is M written as a loop over all its entries (more than _DENSE_FILL of them non-zero)?"""
    return np.count_nonzero(M) > _DENSE_FILL * M.size


def factor(B: np.ndarray) -> Factor | None:
    """B's LU factors (Doolittle, partial pivoting), or None for a singular or non-square B."""
    A = np.array(B, dtype=float)
    n = A.shape[0]
    if A.shape != (n, n):
        return None
    p = np.arange(n)
    for k in range(n):
        r = k + int(np.argmax(np.abs(A[k:, k])))
        if A[r, k] == 0.0:
            return None
        A[[k, r]], p[[k, r]] = A[[r, k]], p[[r, k]]
        A[k + 1:, k] /= A[k, k]
        A[k + 1:, k + 1:] -= np.outer(A[k + 1:, k], A[k, k + 1:])
    return Factor(A, tuple(int(i) for i in p))


@dataclass
class Stage:
    """One product that mixes the axes: `kind` (fwht, reverse, matrix, sum; lu_product, lu_solve: B v and
    B^-1 v by B's LU factors), its input vector `v` as the template computes it, its output symbols `y`
    (one for a sum), a matrix stage's matrix (B for the LU kinds) and the LU kinds' factors."""
    kind: str
    v: ca.SX
    y: ca.SX
    matrix: np.ndarray | None = None
    factor: Factor | None = None

    @property
    def dense(self) -> bool:
        """A matrix stage as a loop over the whole matrix (else over its non-zero entries)."""
        return self.matrix is not None and dense(self.matrix)


@dataclass
class Builder:
    """The stages and coefficient tables recorded while the law is built inside `symbolic()`."""
    stages: list[Stage] = field(default_factory=list)
    params: list[tuple[ca.SX, np.ndarray]] = field(default_factory=list)   # (symbols, their values)

    def _stage(self, kind: str, v, matrix=None, lu: Factor | None = None) -> ca.SX:
        y = ca.SX.sym(f"stage{len(self.stages)}", 1 if kind == "sum" else v.shape[0])
        self.stages.append(Stage(kind, v, y, matrix, lu))
        return y

    def solve(self, B: np.ndarray, v, lu: Factor) -> ca.SX:
        """B^-1 v by B's LU factors `lu` (`factor(B)`); the law's dense products with B, those recorded so far
        and those to come (`product`), use them too."""
        for st in self.stages:
            if st.kind == "matrix" and st.dense and np.array_equal(st.matrix, B):
                st.kind, st.factor = "lu_product", lu
        return self._stage("lu_solve", v, B, lu)

    def scaled(self, coef, v) -> ca.SX:
        """coef * v element by element: nothing for all ones, a literal for one value, else a table."""
        coef = unify_magnitudes(np.asarray(coef, dtype=float))
        if np.all(coef == 1.0):
            return v
        if np.all(coef == coef[0]):
            return float(coef[0]) * v
        p = ca.SX.sym(f"param{len(self.params)}", coef.size)
        self.params.append((p, coef))
        return p * v

    def product(self, M: np.ndarray, plan, v) -> ca.SX:
        """M v for a product that mixes the axes, `plan` being structure's cheapest for M."""
        if plan.kind != "hadamard":
            lu = next((st.factor for st in self.stages if st.kind == "lu_solve" and dense(M)
                       and np.array_equal(st.matrix, M)), None)
            return self._stage("matrix" if lu is None else "lu_product", v, M, lu)
        dr, rows = plan.build.args                   # the plan evaluates hadamard_rows(dr, rows, v)
        used = sorted({t for row in rows for _, t in row})
        terms = {0: self.scaled(dr, v)}
        if 1 in used or 3 in used:
            terms[1] = self._stage("fwht", terms[0])
        if 2 in used:
            terms[2] = self._stage("reverse", terms[0])
        if 3 in used:
            terms[3] = self._stage("reverse", terms[1])
        y = None
        for t in used:
            part = self.scaled([sum(c for c, tt in row if tt == t) for row in rows], terms[t])
            y = part if y is None else y + part
        return y if y is not None else ca.SX.zeros(v.shape[0])

    def total(self, v) -> ca.SX:
        """v_0 + v_1 + ... in index order, a stage of its own (a scalar)."""
        return self._stage("sum", v)


def _dot(coefs: np.ndarray, x: list, acc=None, sign: int = 1):
    """acc + sign sum_j coefs_j x_j over the non-zero coefficients, in index order (acc None: from the
    first term on; None if there is none)."""
    for j in np.flatnonzero(coefs):
        term = float(coefs[j]) * x[j]
        acc = (term if sign > 0 else -term) if acc is None else (acc + term if sign > 0 else acc - term)
    return acc


def evaluate(stage: Stage, v: list) -> list:
    """A stage's output from its input elements, in the operation order of the loops `rolled` writes."""
    if stage.kind == "fwht":
        return fwht(v)
    if stage.kind == "reverse":
        return v[::-1]
    if stage.kind == "sum":
        acc = v[0]
        for x in v[1:]:
            acc = acc + x
        return [acc]
    zero = ca.SX(0)
    if stage.kind == "matrix":
        return [_dot(row, v, None) if np.any(row) else zero for row in stage.matrix]
    A, p, n = stage.factor.packed, stage.factor.p, len(v)
    if stage.kind == "lu_product":        # u = U v, z = L u (rows from the last), y[p[i]] = z[i]
        u = [_dot(A[i, i:], v[i:]) for i in range(n)]
        z = [_dot(A[i, :i], u, u[i]) for i in range(n)]
        y = [zero] * n
        for i in range(n):
            y[p[i]] = z[i]
        return y
    x = []                                # lu_solve: L c = B's rows p of v, then U x = c (rows from the last)
    for i in range(n):
        x.append(_dot(A[i, :i], x, v[p[i]], -1))
    for i in range(n - 1, -1, -1):
        x[i] = _dot(A[i, i + 1:], x[i + 1:], x[i], -1) / float(A[i, i])
    return x


_active: Builder | None = None


@contextmanager
def symbolic():
    """Build the law staged; the context's value is the Builder with its stages and tables."""
    global _active
    previous, _active = _active, Builder()
    try:
        yield _active
    finally:
        _active = previous


def active() -> Builder | None:
    """The builder of the `symbolic()` block law.py is in, or None (the straight-line construction)."""
    return _active


_straight = False


@contextmanager
def straight():
    """Within this block `rolls` is False for every spec: straight-line code at any n (the benchmark's
    comparison, and tests)."""
    global _straight
    previous, _straight = _straight, True
    try:
        yield
    finally:
        _straight = previous


def rolls(spec, task: bool) -> bool:
    """Is this spec's law built staged and written as loops? From ROLL_FROM axes, in the configuration
    modes (in the task modes h(q) and its Jacobian mix the axes everywhere)."""
    return not _straight and not task and spec.n >= ROLL_FROM
