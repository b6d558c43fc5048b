"""Matrices of spec format v1: the named constructions and explicit lists of rows (coupling.matrix,
task.matrix), read with the magnitude rule of controller parameters (docs/spec.md)."""

from __future__ import annotations

from .model import NAMED_MATRICES
from .reader import Ctx, describe, number, short


def named_matrix(name: str, n: int) -> tuple[tuple[float, ...], ...]:
    """The named constructions: Sylvester `hadamard` (n a power of two), `common_difference`."""
    if name == "hadamard":
        h = [[1.0]]
        while len(h) < n:
            h = [row + row for row in h] + [row + [-x for x in row] for row in h]
        return tuple(tuple(r) for r in h)
    rows = [[1.0] * n]
    for k in range(1, n):
        row = [0.0] * n
        row[k - 1], row[k] = 1.0, -1.0
        rows.append(row)
    return tuple(tuple(r) for r in rows)


def read_matrix(ctx: Ctx, value, path: str, n: int):
    if isinstance(value, str):
        if value not in NAMED_MATRICES:
            raise ctx.error(path, f"must be one of {', '.join(NAMED_MATRICES)} or an explicit list of {n} rows; "
                                  f"got {short(value)}")
        if value == "hadamard" and n & (n - 1):
            raise ctx.error(path, f"'hadamard' (Sylvester) needs a power-of-two number of axes, got {n}; "
                                  "use 'common_difference' or an explicit matrix")
        return named_matrix(value, n), value
    if not isinstance(value, list):
        raise ctx.error(path, f"must be one of {', '.join(NAMED_MATRICES)} or a list of {n} rows, got {describe(value)}")
    if len(value) != n:
        raise ctx.error(path, f"must have {n} rows (one per axis), got {len(value)}")
    rows = []
    for i, row in enumerate(value):
        if not isinstance(row, list) or len(row) != n:
            got = f"{len(row)} entries" if isinstance(row, list) else describe(row)
            raise ctx.error(f"{path}[{i}]", f"must be a row of {n} numbers, got {got}")
        rows.append(tuple(number(ctx, x, f"{path}[{i}][{j}]", param=True) for j, x in enumerate(row)))
    return tuple(rows), None
