"""The C text of the stages of a rolled kernel (loops.py): the Walsh-Hadamard butterfly, a matrix
product, and the constant tables."""

from __future__ import annotations

import numpy as np

from ..emit.ctext import real_literal


class NotRollable(Exception):
    """The template is not per-axis arithmetic between its stages: the caller writes straight-line code."""


def matrix_lines(matrix: np.ndarray, dense: bool, s: int, table: str, dst: str, src, ctype: str,
                 zero: str) -> tuple[list[str], int]:
    """dst = matrix src as C: a loop over the whole matrix (table its entries row by row), or over its
    non-zero entries (table their values; `sparse_index_tables` the row pointers and column indices).
    Each row is accumulated from zero in column order. Returns the lines and the operation count."""
    n = matrix.shape[0]
    if dense:
        inner = [f"    for (j = 0; j < {n}; j++) {{",
                 f"        acc = acc + ({table}[(i * {n}) + j] * {src('j')});"]
        ops = 2 * matrix.size
    else:
        inner = [f"    for (j = rp{s}[i]; j < rp{s}[i + 1]; j++) {{",
                 f"        acc = acc + ({table}[j] * {src(f'ci{s}[j]')});"]
        ops = 2 * int(np.count_nonzero(matrix))
    return [f"for (i = 0; i < {n}; i++) {{", f"    {ctype} acc = {zero};", *inner, "    }",
            f"    {dst}[i] = acc;", "}"], ops


def lu_lines(kind: str, lu, s: int, table: str, dst: str, src, ctype: str, zero: str) -> tuple[list[str], int, str]:
    """The LU kinds' C in staged.evaluate's operation order, `table` being the packed factors `lu` row by
    row. lu_product: dst = L U src, and the consumers read element i of the product at qi<s>[i] (the inverse
    of p); lu_solve: dst = src at pi<s> (p), then U^-1 L^-1 dst, both substitutions in place. Returns the lines, the
    operation count and the permutation's table."""
    n = lu.packed.shape[0]

    def row(lo: str, hi: str, op: str, x) -> list[str]:
        return [f"    for (j = {lo}; j < {hi}; j++) {{", f"        acc = acc {op} ({table}[(i * {n}) + j] * {x('j')});",
                "    }"]
    own = lambda idx: f"{dst}[{idx}]"                   # noqa: E731
    if kind == "lu_product":
        lines = [f"for (i = 0; i < {n}; i++) {{", f"    {ctype} acc = {zero};", *row("i", str(n), "+", src),
                 f"    {dst}[i] = acc;", "}",
                 f"for (i = {n - 1}; i > 0; i--) {{", f"    {ctype} acc = {dst}[i];", *row("0", "i", "+", own),
                 f"    {dst}[i] = acc;", "}"]
        return lines, 2 * n * n, table_decl(f"qi{s}", [str(int(i)) for i in np.argsort(lu.p)], "int")
    lines = [f"for (i = 0; i < {n}; i++) {{", f"    {dst}[i] = {src(f'pi{s}[i]')};", "}",
             f"for (i = 1; i < {n}; i++) {{", f"    {ctype} acc = {dst}[i];", *row("0", "i", "-", own),
             f"    {dst}[i] = acc;", "}",
             f"for (i = {n - 1}; i >= 0; i--) {{", f"    {ctype} acc = {dst}[i];", *row("i + 1", str(n), "-", own),
             f"    {dst}[i] = acc / {table}[(i * {n}) + i];", "}"]
    return lines, 2 * n * (n - 1) + n, table_decl(f"pi{s}", [str(i) for i in lu.p], "int")


def sparse_index_tables(matrix: np.ndarray, s: int) -> list[str]:
    """The row pointers rp<s> and column indices ci<s> of the matrix's non-zero entries, row by row."""
    rows, cols = [0], []
    for row in matrix:
        cols += [int(j) for j in np.flatnonzero(row)]
        rows.append(len(cols))
    return [table_decl(f"rp{s}", [str(r) for r in rows], "int"), table_decl(f"ci{s}", [str(c) for c in cols], "int")]


def fwht_lines(a: str, n: int, ctype: str, src=None) -> list[str]:
    """The butterfly into array a, in passes of up to three levels: each pass loads 2, 4 or 8 elements of
    stride s (the levels done so far), runs its levels in registers and stores them into a. The same
    additions and subtractions on the same operands as `lincomb.fwht` (level h = 1, 2, 4, ... in that
    order), with a load and a store per element and pass instead of per level. `src(index)`: where the
    first pass loads from (the stage's input, when the transform is not in place), a itself by default."""
    lines = []
    levels, s = n.bit_length() - 1, 1
    while levels > 0:
        r = min(3, levels)
        size = 1 << r
        lines += [f"for (i = 0; i < {n}; i = i + {size * s}) {{", f"    for (j = i; j < (i + {s}); j++) {{"]
        index = [f"j + {m * s}" if m else "j" for m in range(size)]
        load = src if src is not None and s == 1 else (lambda idx: f"{a}[{idx}]")
        body = [f"const {ctype} b0_{m} = {load(index[m])};" for m in range(size)]
        for level in range(r):
            h = 1 << level
            for m in range(size):
                lo = m & ~h
                op = "+" if m == lo else "-"
                body.append(f"const {ctype} b{level + 1}_{m} = b{level}_{lo} {op} b{level}_{lo + h};")
        body += [f"{a}[{index[m]}] = b{r}_{m};" for m in range(size)]
        lines += [*("        " + b for b in body), "    }", "}"]
        levels -= r
        s *= size
    return lines


def affine(column) -> tuple[int, int]:
    """(stride, offset) with column[k] = stride k + offset for every axis k, or NotRollable."""
    offset = column[0]
    stride = column[1] - offset if len(column) > 1 else 1
    if stride <= 0 or any(c != offset + stride * k for k, c in enumerate(column)):
        raise NotRollable("an array is not read or written with a stride per axis")
    return stride, offset


def table_decl(name: str, items: list[str], ctype: str) -> str:
    """`static const ctype name[len] = { ... };`, wrapped at about 100 columns, the items separated by a comma
    alone (a dense 256 x 256 table: 65536 of them)."""
    rows, row = [], ""
    for item in items:
        if row and len(row) + len(item) + 1 > 96:
            rows.append(row + ",")
            row = item
        else:
            row = item if not row else f"{row},{item}"
    rows.append(row)
    body = "\n".join("    " + r for r in rows)
    return f"static const {ctype} {name}[{len(items)}] = {{\n{body}\n}};"


def element(name: str, index: tuple[int, int]) -> str:
    """name[stride * k + offset], the element of axis k of an array laid out with that stride."""
    stride, offset = index
    if stride == 1:
        return f"{name}[k + {offset}]" if offset else f"{name}[k]"
    return f"{name}[({stride} * k) + {offset}]" if offset else f"{name}[{stride} * k]"


class Tables:
    """The static const tables of a kernel, one per distinct list of values (as written in the real type)."""

    def __init__(self, real: str, ctype: str):
        self.real, self.ctype = real, ctype
        self.names: dict[tuple, str] = {}
        self.decls: list[str] = []

    def table(self, values, prefix: str = "c") -> str:
        key = (prefix, tuple(real_literal(v, self.real) for v in values))
        if key not in self.names:
            name = f"{prefix}{len(self.names)}"
            self.names[key] = name
            self.decls.append(table_decl(name, [real_literal(v, self.real).strip("()") for v in values], self.ctype))
        return self.names[key]
