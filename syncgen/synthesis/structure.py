"""Matrix-vector products that exploit what the design knows about its constant matrices.

`apply(M, v)` returns the SX expression of M @ v for a constant matrix M, with the value of the
dense product up to floating-point reassociation, in as few operations as the structures below
allow. Each structure is detected numerically from M alone and accepted only when the matrix it
reconstructs agrees with M entry by entry to TOL relative to the row's largest entry; otherwise
the next (more general) form is used, down to the dense product without its zero entries.

Forms, cheapest found wins (`plan(M).kind` names it):

* ``zero``, ``diagonal``: nothing, or one product per output (none for +-1 entries).
* ``hadamard``: M = (D0 + D1 H + D2 J + D3 J H) Dr, H the n x n Sylvester-Hadamard matrix
  (n a power of two), J the reversal permutation (J v)_i = v_(n-1-i), D0..D3 and Dr diagonal.
  Evaluated as u = Dr v, w = H u by the fast Walsh-Hadamard transform (n log2 n additions and
  subtractions), y_i = d0_i u_i + d1_i w_i + d2_i u_r + d3_i w_r with r = n-1-i.
  This covers c H (T, T^-1 = H / n, lambda T^-1), Omega = I + diag(alpha) S H with
  S = diag(sign(diag H)), Omega diag(1/a), diag(a) H^-1 and, for a scalar alpha,
  diag(a) Omega^-1: with X = S H one has H S H = n J, hence X^2 = n S J,
  X^3 = (-1)^m n J H, X^4 = (-1)^m n^2 I (m = log2 n), so
  (I + alpha X)^-1 = (I - alpha X + alpha^2 X^2 - alpha^3 X^3) / (1 - (-1)^m alpha^4 n^2),
  a member of the family (derivation in `omega_inverse`). With a per-axis alpha the inverse is
  dense in general and stays so. A fit whose terms cancel heavily (its rounding-error bound more
  than AMPLIFICATION times the dense product's; possible at n = 4, where the four terms of a row
  are dependent) is refused.
* ``general``: per row, the non-zero entries only; entries of equal magnitude (to a few units in
  the last place, as in a numerically computed inverse) share one multiplication, so +-1 entries
  cost an addition or subtraction only.

`dense()` switches the structure off (the plain CasADi product), for references and benchmarks.
While the law is built staged (`staged`, many axes), a product that mixes the axes is the builder's.
The SX the plans build (linear combinations, the transform) is written by `lincomb`.
"""

from __future__ import annotations

import itertools
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from typing import Callable

import casadi as ca
import numpy as np

from . import staged
from .lincomb import SNAP as _SNAP, combine_rows, hadamard_cost, hadamard_rows, lincomb_cost, unify_magnitudes

TOL = 1e-12          # accepted reconstruction error, relative to the largest entry of the row
AMPLIFICATION = 4.0  # accepted growth of the rounding-error bound over the dense product's


# ---------------------------------------------------------------------------------------- helpers

def is_power_of_two(n: int) -> bool:
    """Is n one of 1, 2, 4, 8, ...?"""
    return n >= 1 and n & (n - 1) == 0


def sylvester(n: int) -> np.ndarray:
    """The n x n Sylvester-Hadamard matrix, H[i, j] = (-1)^popcount(i & j) (n a power of two)."""
    if not is_power_of_two(n):
        raise ValueError(f"no Sylvester-Hadamard matrix of order {n}")
    idx = np.arange(n)
    bits = np.bitwise_and.outer(idx, idx)
    parity = np.zeros_like(bits)
    while np.any(bits):
        parity ^= bits & 1
        bits >>= 1
    return 1.0 - 2.0 * parity


def omega_inverse(alpha: float, n: int) -> np.ndarray:
    """(I + alpha S H)^-1 for a scalar alpha by the closed form above (the test checks it against
    numpy's inverse). H S H = n J: (H S H)[i, k] = sum_j (-1)^parity(j & (i ^ k ^ (n - 1))), which is
    n when k = n - 1 - i and 0 otherwise; J S J = S' with S S' = (-1)^m I gives the powers of X."""
    H = sylvester(n)
    S = np.diag(np.diag(H))
    J = np.eye(n)[::-1]
    m = n.bit_length() - 1
    X = S @ H
    X2 = n * S @ J
    X3 = (-1.0) ** m * n * J @ H
    return (np.eye(n) - alpha * X + alpha ** 2 * X2 - alpha ** 3 * X3) / (1.0 - (-1.0) ** m * alpha ** 4 * n ** 2)


def _row_ok(M: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Per row: does R reconstruct M to TOL relative to the row's largest entry (zero rows exactly)?"""
    scale = np.max(np.abs(M), axis=1) if M.shape[1] else np.zeros(M.shape[0])
    err = np.max(np.abs(M - R), axis=1) if M.shape[1] else np.zeros(M.shape[0])
    return err <= TOL * scale


def _snap(c: float, nice) -> float:
    """c, or the first of the `nice` values within _SNAP of it (relative)."""
    for v in nice:
        if abs(c - v) <= _SNAP * abs(v):
            return float(v)
    return c


# ------------------------------------------------------------------------------------------ plans

@dataclass(frozen=True)
class Plan:
    """How `apply` evaluates M @ v: `kind`, its operation count and the builder."""
    kind: str
    cost: int
    build: Callable[[list], list]


def _general(M: np.ndarray) -> Plan:
    """Per row the non-zero entries only, equal magnitudes sharing a product (`zero`, `diagonal`, `general`)."""
    M = unify_magnitudes(M)
    rows = [[(float(M[i, j]), j) for j in range(M.shape[1]) if M[i, j] != 0] for i in range(M.shape[0])]
    cost = sum(lincomb_cost([c for c, _ in row]) for row in rows)
    nnz = sum(len(r) for r in rows)
    kind = "zero" if nnz == 0 else (
        "diagonal" if M.shape[0] == M.shape[1] and all(j == i for i, r in enumerate(rows) for _, j in r) else "general")
    return Plan(kind, cost, partial(combine_rows, rows))


def _scale_columns(M: np.ndarray, H: np.ndarray) -> list[np.ndarray]:
    """Candidate right diagonals dr such that M diag(dr)^-1 may be in the Hadamard family.

    Off the positions (i, i) and (i, n-1-i), (M o H)[i, j] = (d1_i + s_j d3_i) dr_j: within each
    class of columns of equal s_j = H[j, j], M o H is of rank one there. dr is read from one row per
    class and carried to the columns that row cannot see through a common column of another row.
    The relative scale of the two classes is free (H S = J H keeps the family closed under
    diag(a I + b S)) but only the right one avoids the J terms: it is taken from a row that sees
    both classes off its diagonal, as it does when M = (D0 + D1 H) Dr. Both variants are returned."""
    n = M.shape[0]
    mask = n - 1
    N = M * H
    rows = np.arange(n)
    struct = np.zeros((n, n), dtype=bool)
    struct[rows, rows] = True
    struct[rows, mask ^ rows] = True
    s = np.diag(H)
    dr = np.zeros(n)
    for cls in (1.0, -1.0):
        cols = [int(j) for j in np.flatnonzero(s == cls)]
        avail = (~struct[:, cols]) & (N[:, cols] != 0)
        if not avail.any():
            return []
        i0 = int(np.argmax(avail.sum(axis=1)))
        known = {cols[k]: N[i0, cols[k]] for k in np.flatnonzero(avail[i0])}
        while len(known) < len(cols):
            progress = False
            for j in (j for j in cols if j not in known):
                for i in range(n):
                    if struct[i, j] or N[i, j] == 0:
                        continue
                    ref = next((k for k in known if not struct[i, k] and N[i, k] != 0), None)
                    if ref is not None:
                        known[j] = N[i, j] * known[ref] / N[i, ref]
                        progress = True
                        break
            if not progress:
                return []
        for j, val in known.items():
            dr[j] = val
        big = cols[int(np.argmax(np.abs(dr[cols])))]
        dr[cols] = dr[cols] / dr[big]
    if np.any(dr == 0) or not np.all(np.isfinite(dr)):
        return []
    out = [dr]
    minus = s < 0
    for i in range(n):                  # link the classes: B[i, j] equal for every j != i
        q = {}
        for j in range(n):
            if j != i and N[i, j] != 0:
                q.setdefault(s[j] > 0, N[i, j] / dr[j])
        if len(q) == 2:
            linked = dr.copy()
            linked[minus] *= q[False] / q[True]
            if not np.allclose(linked, dr, rtol=0, atol=0):
                out.insert(0, linked)
            break
    return out


def _fit_row(b: np.ndarray, basis: np.ndarray, unique: bool):
    """The cheapest exact [(coef, term)] for one row b over the basis columns, or None."""
    scale = np.max(np.abs(b))
    if scale == 0:
        return []
    nice = [1.0, -1.0] + sorted({float(x) for x in np.concatenate([b, -b]) if x != 0})

    def exact(subset):
        A = basis[:, subset]
        coef = np.linalg.lstsq(A, b, rcond=None)[0]
        coef[np.abs(coef) <= 1e-14 * scale] = 0.0
        for cand in ([_snap(float(c), nice) for c in coef], [float(c) for c in coef]):
            if np.max(np.abs(A @ np.array(cand) - b)) <= TOL * scale:
                return [(c, t) for c, t in zip(cand, subset) if c != 0]
        return None

    if unique:              # n >= 8: the four basis rows are independent, the coefficients unique
        full = np.linalg.lstsq(basis, b, rcond=None)[0]
        if np.max(np.abs(basis @ full - b)) > TOL * scale:
            return None
        keep = tuple(t for t in range(4) if abs(full[t]) > 1e-14 * scale)
        return exact(keep) if keep else None
    best = None
    for size in range(1, 5):
        for subset in itertools.combinations(range(4), size):
            terms = exact(subset)
            if terms is not None:
                cost = lincomb_cost([c for c, _ in terms])
                if best is None or cost < best[0]:
                    best = (cost, terms)
        if best is not None:
            return best[1]
    return None


def _hadamard_fit(B: np.ndarray, H: np.ndarray):
    """Per row the cheapest exact combination of u_i, w_i, u_r, w_r (w = H u, r = n-1-i):
    a list of [(coef, term index)] per row, term 0 = u_i, 1 = w_i, 2 = u_r, 3 = w_r; None if a
    row is out of the family."""
    n = B.shape[0]
    mask = n - 1
    eye = np.eye(n)
    rows = []
    for i in range(n):
        r = mask ^ i
        basis = np.stack([eye[i], H[i], eye[r], H[r]], axis=1)         # n x 4
        terms = _fit_row(B[i], basis, unique=n >= 8)
        if terms is None:
            return None
        rows.append(terms)
    return rows


def _amplification(M: np.ndarray, dr: np.ndarray, rows) -> float:
    """How much larger the structured evaluation's rounding-error bound can be than the dense
    product's: per row, (|d0| + |d2| + n (|d1| + |d3|)) max|dr| (|w_i| <= sum |u|) against
    sum_j |M_ij|. Fits whose terms cancel heavily (possible for n = 4, where the four terms are
    dependent) are refused."""
    n = M.shape[0]
    worst = 0.0
    for i, terms in enumerate(rows):
        if not terms:
            continue
        t = {k: abs(c) for c, k in terms}
        bound = (t.get(0, 0.0) + t.get(2, 0.0) + n * (t.get(1, 0.0) + t.get(3, 0.0))) * float(np.max(np.abs(dr)))
        worst = max(worst, bound / float(np.sum(np.abs(M[i]))))
    return worst


def _reconstruction(rows, H: np.ndarray) -> np.ndarray:
    """The matrix the fitted rows evaluate, before the right diagonal: row i from u_i, w_i, u_r, w_r."""
    n = H.shape[0]
    mask = n - 1
    eye = np.eye(n)
    R = np.zeros((n, n))
    for i, terms in enumerate(rows):
        r = mask ^ i
        vecs = (eye[i], H[i], eye[r], H[r])
        for c, t in terms:
            R[i] += c * vecs[t]
    return R


def _dominant_magnitude(rows) -> float | None:
    """The most frequent coefficient magnitude of the fit (1 among equals), None for no coefficient."""
    mags: dict[float, int] = {}
    for terms in rows:
        for c, _ in terms:
            mags[abs(c)] = mags.get(abs(c), 0) + 1
    if not mags:
        return None
    return max(mags, key=lambda m: (mags[m], m == 1.0))


def _hadamard(M: np.ndarray) -> Plan | None:
    """The cheapest exact Hadamard-family plan for M over the candidate right diagonals, or None."""
    n = M.shape[0]
    if M.shape != (n, n) or n < 2 or not is_power_of_two(n):
        return None
    H = sylvester(n)
    queue = [np.ones(n)] + _scale_columns(M, H)
    tried: list[np.ndarray] = []
    best = None
    while queue:
        dr = queue.pop(0)
        if any(np.array_equal(dr, t) for t in tried) or len(tried) >= 8:
            continue
        tried.append(dr)
        rows = _hadamard_fit(M / dr[None, :], H)
        if rows is None:
            continue
        # the exact check of the whole plan, as it will be evaluated
        R = _reconstruction(rows, H)
        if not np.all(_row_ok(M, R * dr[None, :])) or _amplification(M, dr, rows) > AMPLIFICATION:
            continue
        cost = hadamard_cost(dr, rows)
        if best is None or cost < best[0]:
            best = (cost, dr, rows)
        # rescaled so that the most frequent coefficient magnitude becomes 1 (its products vanish)
        kappa = _dominant_magnitude(rows)
        if kappa is not None and kappa != 1.0:
            queue.append(dr * kappa)
    if best is None:
        return None
    cost, dr, rows = best
    return Plan("hadamard", cost, partial(hadamard_rows, dr, rows))


def plan(M) -> Plan:
    """The cheapest exact evaluation of M @ v found for the constant matrix M."""
    M = np.atleast_2d(np.asarray(M, dtype=float))
    if not np.all(np.isfinite(M)):
        raise ValueError("non-finite entry in a constant matrix")
    best = _general(M)
    if best.kind in ("zero", "diagonal"):
        return best
    had = _hadamard(M)
    if had is not None and had.cost < best.cost:
        best = had
    return best


_dense_only = False


@contextmanager
def dense():
    """Within this block `apply` is the plain dense product CasADi would form (ca.DM(M) @ v): the
    reference the benchmark and the tests compare the structured forms with."""
    global _dense_only
    previous, _dense_only = _dense_only, True
    try:
        yield
    finally:
        _dense_only = previous


def apply(M: np.ndarray, v: ca.SX, cols=None) -> ca.SX:
    """M @ v for a constant matrix M and an SX column v, structured (see the module docstring); with `cols`,
    M diag(cols) @ v (staged, outside the Hadamard family: the scaling, then the product with M itself)."""
    M = np.atleast_2d(np.asarray(M, dtype=float))
    full = M if cols is None else M @ np.diag(cols)
    if _dense_only:
        return ca.DM(full) @ v
    v = ca.SX(v)
    if v.shape != (M.shape[1], 1):
        raise ValueError(f"apply: {M.shape[0]}x{M.shape[1]} matrix times a {v.shape[0]}x{v.shape[1]} vector")
    chosen = plan(full)
    builder = staged.active()
    if builder is not None and chosen.kind not in ("zero", "diagonal"):     # a product that mixes the axes
        if cols is not None and chosen.kind != "hadamard":
            return builder.product(M, plan(M), builder.scaled(cols, v))
        return builder.product(full, chosen, v)
    out = chosen.build([v[k] for k in range(M.shape[1])])
    return ca.vertcat(*out) if out else ca.SX(0, 1)


def apply_inverse(B: np.ndarray, v: ca.SX, scale, inverse: np.ndarray | None = None) -> ca.SX:
    """diag(scale) B^-1 @ v (scale: a number, or one per row), `inverse` being B^-1 as the design computed it
    (numpy's by default): the product with that matrix; staged, for a dense B outside the Hadamard family,
    the substitutions with B's LU factors, which the law's products with B then share (staged.Builder)."""
    inverse = np.linalg.inv(B) if inverse is None else inverse
    M = scale * inverse if np.ndim(scale) == 0 else np.diag(scale) @ inverse
    builder = staged.active()
    if builder is not None and not _dense_only and staged.dense(B) and plan(M).kind == "general":
        lu = staged.factor(B)
        if lu is not None:
            return builder.scaled(np.broadcast_to(np.asarray(scale, dtype=float), (B.shape[0],)).copy(), builder.solve(B, ca.SX(v), lu))
    return apply(M, v)
