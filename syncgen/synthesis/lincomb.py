"""The SX arithmetic of a structured product: linear combinations and the Walsh-Hadamard transform.

`structure` decides how a constant matrix-vector product is evaluated (its plans); this module
writes the SX of what a plan evaluates, in as few operations as the coefficients allow, and counts
those operations so that plans can be compared before any SX is built:

* `lincomb(terms)`: sum c x over (c, x) terms, zero coefficients skipped, +-1 ones as additions and
  subtractions, one multiplication per distinct magnitude; `lincomb_cost` its operation count.
* `fwht(u)`: H u for the Sylvester-Hadamard matrix H, n log2 n additions and subtractions.
* `combine_rows`, `hadamard_rows`: the outputs of a `general` and of a `hadamard` plan, row by row;
  `hadamard_cost` the latter's operation count.
"""

from __future__ import annotations

import bisect

import casadi as ca
import numpy as np

SNAP = 8 * np.finfo(float).eps   # coefficients this close (relative) count as one value


def fwht(u: list) -> list:
    """H u for the Sylvester-Hadamard H, by the in-place butterfly: n log2 n additions/subtractions."""
    u = list(u)
    n = len(u)
    h = 1
    while h < n:
        for start in range(0, n, 2 * h):
            for j in range(start, start + h):
                a, b = u[j], u[j + h]
                u[j], u[j + h] = a + b, a - b
        h *= 2
    return u


def _lincomb_groups(terms):
    """Group (coef, x) terms by |coef| (first appearance order): [(magnitude, [(sign, x), ...]), ...]."""
    groups: dict[float, list] = {}
    for c, x in terms:
        groups.setdefault(abs(c), []).append((1 if c > 0 else -1, x))
    return list(groups.items())


def lincomb_cost(coefs) -> int:
    """Operations of `lincomb` for these non-zero coefficients."""
    coefs = [c for c in coefs if c != 0]
    if not coefs:
        return 0
    mags = {abs(c) for c in coefs}
    cost = len(coefs) - 1 + sum(1 for m in mags if m != 1.0)
    if all(c < 0 for c in coefs) and mags == {1.0}:
        cost += 1                                 # the one negation left
    return cost


def lincomb(terms) -> ca.SX:
    """sum coef * x over (coef, x) terms: zero coefficients skipped, +-1 ones as additions and
    subtractions, one multiplication per distinct magnitude: c (x1 - x2 + ...)."""
    terms = [(float(c), x) for c, x in terms if c != 0]
    if not terms:
        return ca.SX(0)
    parts = []                    # (sign, expr)
    for mag, members in _lincomb_groups(terms):
        pos = [x for s, x in members if s > 0]
        neg = [x for s, x in members if s < 0]
        if pos:
            acc, sign = pos[0], 1
            for x in pos[1:]:
                acc = acc + x
            for x in neg:
                acc = acc - x
        else:
            acc, sign = neg[0], -1
            for x in neg[1:]:
                acc = acc + x
        parts.append([sign, mag, acc])
    if all(p[0] < 0 for p in parts):
        scaled = next((p for p in parts if p[1] != 1.0), None)
        if scaled is not None:                    # fold the sign into one multiplication
            scaled[0], scaled[1] = 1, -scaled[1]
    exprs = [(s, acc if m == 1.0 else m * acc) for s, m, acc in parts]
    first = next((k for k, (s, _) in enumerate(exprs) if s > 0), None)
    if first is None:
        total = exprs[0][1]
        for _, e in exprs[1:]:
            total = total + e
        return -total
    total = exprs[first][1]
    for k, (s, e) in enumerate(exprs):
        if k != first:
            total = total + e if s > 0 else total - e
    return total


def unify_magnitudes(M: np.ndarray) -> np.ndarray:
    """M (a matrix or a vector) with entries whose magnitudes agree to a few units in the last place (the rounding of an
    inverse computed numerically, say) replaced by one representative, so that they share a product.
    The representative is the first magnitude seen (row by row) within SNAP of the entry; the ones
    seen so far are kept sorted, so that only the neighbours of a magnitude are compared (a dense
    256 x 256 inverse has 65536 distinct magnitudes)."""
    reps: list[float] = []            # sorted magnitudes seen
    first: dict[float, int] = {}      # magnitude -> order of first appearance
    out = M.copy()
    for idx in zip(*np.nonzero(M)):
        m = abs(float(M[idx]))
        lo = bisect.bisect_left(reps, m * (1 - 2 * SNAP))
        hi = bisect.bisect_right(reps, m * (1 + 2 * SNAP))
        near = [r for r in reps[lo:hi] if abs(m - r) <= SNAP * r]
        if near:
            out[idx] = np.copysign(min(near, key=first.__getitem__), M[idx])
        else:
            first[m] = len(first)
            bisect.insort(reps, m)
    return out


def combine_rows(rows, v: list) -> list:
    """Each output as the linear combination of v its row lists: rows[i] = [(coef, j), ...]."""
    return [lincomb([(c, v[j]) for c, j in row]) for row in rows]


def _uses_transform(rows) -> bool:
    """Does the Hadamard fit read w = H u anywhere (its terms 1 and 3)?"""
    return any(t in (1, 3) for terms in rows for _, t in terms)


def hadamard_cost(dr, rows) -> int:
    """Operations of `hadamard_rows`: the right diagonal, the transform if used, the rows."""
    n = len(dr)
    log2n = n.bit_length() - 1
    return (sum(lincomb_cost([c for c, _ in terms]) for terms in rows)
            + (n * log2n if _uses_transform(rows) else 0) + sum(lincomb_cost([d]) for d in dr))


def hadamard_rows(dr, rows, v: list) -> list:
    """u = diag(dr) v, w = H u (if used), then row i over (u_i, w_i, u_r, w_r), r = n-1-i:
    rows[i] = [(coef, term index), ...] as `structure` fits them."""
    mask = len(dr) - 1
    uses_w = _uses_transform(rows)
    u = [x if d == 1.0 else lincomb([(float(d), x)]) for d, x in zip(dr, v)]
    w = fwht(u) if uses_w else None
    out = []
    for i, terms in enumerate(rows):
        r = mask ^ i
        pick = (u[i], w[i] if uses_w else None, u[r], w[r] if uses_w else None)
        out.append(lincomb([(c, pick[t]) for c, t in terms]))
    return out
