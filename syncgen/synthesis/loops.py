"""The C text of a staged kernel as loops: one loop body per segment, the stages between them.

Every per-axis value is computed in the last segment it can be (the earliest segment of its
consumers: a stage's input by that stage, an output by the end), so that little is carried from one
segment to the next; what is, is kept in an array. A segment is one loop `for (k = 0; k < N; k++)`
when every axis's values there form the same body: the same operators, on the same kinds of operand
(element k of an input or an array, a constant), in the same order; a constant that differs between
axes is read from a `static const` table. The stages: the Walsh-Hadamard butterfly in place
(n log2 n additions and subtractions, in `lincomb.fwht`'s order), a reversal read through its index
(no copy), a matrix as a loop over all its entries or over its non-zero ones (row pointers, column
indices and values), the sum. Arrays whose lifetimes (segment L at time 2L, stage s at 2s + 1) do not
overlap share one name. Statements are written as `cemit` writes them (the same operator texts and
the same reuse of a repeated division or library call), so every promise of the straight-line
kernel holds for the loops.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..emit.ctext import real_literal
from .cemit import _ARITH, _COMMUTATIVE, _REUSED, Kernel, _expression
from .loopstages import NotRollable, Tables, affine, element, fwht_lines, lu_lines, matrix_lines, sparse_index_tables
from .rolled import MIXED, Store, Template, Val


def emit(template: Template, in_names: list[str], out_names: list[str], n: int, real: str, ctype: str,
         carried: tuple[str, ...] = ()) -> Kernel | None:
    """The kernel as loops, or None when the template does not roll: a value that mixes axes outside a
    stage, an output element computed from another axis, bodies that differ between axes."""
    fun, vals, stores = template.walk(n)
    try:
        return _Program(fun, template, vals, stores, n, real, ctype, in_names, out_names).kernel(carried)
    except NotRollable:
        return None


class _Program:
    def __init__(self, fun: ca.Function, template: Template, vals: list[Val], stores: list[Store], n: int,
                 real: str, ctype: str, in_names: list[str], out_names: list[str]):
        self.vals, self.n, self.real, self.ctype = vals, n, real, ctype
        self.in_names, self.out_names = in_names, out_names
        self.stages, self.params = template.stages, template.params
        self.n_seg = len(self.stages) + 1
        if any(v.axis == MIXED for v in vals):
            raise NotRollable("a value mixes axes outside a stage")
        self._places(fun, stores)
        self._inputs_of_stages()
        self._schedule()
        self._cut()
        self._arrays()
        self.tables = Tables(real, ctype)
        self.lines: list[str] = []
        self.ops = self.calls = 0
        self.read: set[int] = set()
        self.loops: set[str] = set()

    # ----------------------------------------------------------------------------------- placement
    def _places(self, fun: ca.Function, stores: list[Store]) -> None:
        """Each store's destination and axis: ('out', o) element nz, ('v', s) or ('scalar', o)."""
        n_out = len(self.out_names)
        self.stores = []
        for st in stores:
            axis = self.vals[st.val].axis
            if st.out >= n_out:
                dest, axis = ("v", st.out - n_out), st.nz
            elif fun.nnz_out(st.out) == 1 and self.n > 1:
                dest, axis = ("scalar", st.out), None
            elif axis is None and fun.nnz_out(st.out) == self.n:
                dest, axis = ("out", st.out), st.nz          # a constant, stored per axis
            elif axis is None:
                raise NotRollable(f"output {st.out}: a constant element of a longer array")
            else:
                dest = ("out", st.out)
            self.stores.append((st, dest, axis))

    def _inputs_of_stages(self) -> None:
        """A stage's input is an existing array (`alias`: an input, another stage's output) or the array
        its values are stored into, one for stages with the very same input (`source`)."""
        elems: dict[int, list] = {s: [None] * self.n for s in range(len(self.stages))}
        for st, dest, axis in self.stores:
            if dest[0] == "v":
                elems[dest[1]][axis] = st.val
        self.alias: dict[int, tuple] = {}
        self.source: dict[int, int] = {}
        first: dict[tuple, int] = {}
        for s, ids in elems.items():
            refs = {self._whole(self.vals[v], k) for k, v in enumerate(ids)}
            ref = refs.pop() if len(refs) == 1 else None
            if ref is not None:
                self.alias[s] = ref
            else:
                self.source[s] = first.setdefault(tuple(ids), s)

    def _whole(self, v: Val, k: int) -> tuple | None:
        """The array v is element k of (('in', i, base) or ('y', s)), if it is one."""
        if v.kind != "in" or v.axis != k:
            return None
        src, idx, nz = v.ref
        return ("in", idx, nz - k) if src == "in" else (("y", idx) if src == "y" else None)

    def _needed(self, dest: tuple) -> bool:
        return dest[0] != "v" or (dest[1] not in self.alias and self.source[dest[1]] == dest[1])

    def _schedule(self) -> None:
        """seg[i]: the segment each per-axis operation is computed in, as late as its consumers allow. An
        output is wanted by the segment before the first sum (chk's, the last stage): so the outputs are not
        carried across that sum in arrays."""
        last = next((s for s, st in enumerate(self.stages) if st.kind == "sum"), self.n_seg - 1)
        self.seg = [v.level for v in self.vals]
        latest = [None] * len(self.vals)
        for st, dest, axis in self.stores:
            if self._needed(dest):
                bound = dest[1] if dest[0] == "v" else last
                latest[st.val] = bound if latest[st.val] is None else min(latest[st.val], bound)
        for i in range(len(self.vals) - 1, -1, -1):
            v = self.vals[i]
            if v.kind != "op" or v.axis is None:
                continue
            self.seg[i] = max(latest[i], v.level) if latest[i] is not None else v.level
            for a in v.args:
                latest[a] = self.seg[i] if latest[a] is None else min(latest[a], self.seg[i])

    def _cut(self) -> None:
        """Per segment the body of each axis (values and stores, in instruction order) and the scalar
        statements; every axis's body must have the same shape."""
        n = self.n
        items = [[[] for _ in range(n)] for _ in range(self.n_seg)]
        self.scalars: list[list] = [[] for _ in range(self.n_seg)]
        for i, v in enumerate(self.vals):
            if v.kind == "op":
                (self.scalars[v.level] if v.axis is None else items[self.seg[i]][v.axis]).append((v.at, "op", i))
        for st, dest, axis in self.stores:
            if not self._needed(dest):
                continue
            v = self.vals[st.val]
            seg = self.seg[st.val] if v.kind == "op" else (dest[1] if dest[0] == "v" else max(v.level, 0))
            if axis is None:
                self.scalars[v.level].append((st.at, "store", (st, dest)))
            else:
                items[seg][axis].append((st.at, "store", (st, dest)))
        self.pos: dict[int, int] = {}
        for seg in items:
            for body in seg:
                body.sort(key=lambda item: item[0])
                for p, (_, kind, x) in enumerate(body):
                    if kind == "op":
                        self.pos[x] = p
        for lst in self.scalars:
            lst.sort(key=lambda item: item[0])
        self.shapes, self.consts, self.indices = [], [], []
        for seg_no, seg in enumerate(items):
            shapes, consts, indices = zip(*(self._shape(body, seg_no) for body in seg))
            if any(sh != shapes[0] for sh in shapes):
                raise NotRollable(f"segment {seg_no}: the axes' bodies differ")
            self.shapes.append(shapes[0])
            self.consts.append(list(zip(*consts)))
            self.indices.append([affine(column) for column in zip(*indices)])

    def _descr(self, u: int, seg: int, consts: list, indices: list) -> tuple:
        """How value u is read in segment seg; a constant's value and an input element's index are
        appended to consts and indices (they may differ between axes)."""
        v = self.vals[u]
        if v.kind == "const":
            consts.append(v.ref[0])
            return ("c",)
        if v.kind == "in":
            src, idx, nz = v.ref
            if src == "in":
                indices.append(nz)
            return (src, idx)
        if v.axis is None:
            return ("z", u)
        return ("loc", self.pos[u]) if self.seg[u] == seg else ("prev", self.seg[u], self.pos[u])

    def _shape(self, body: list, seg: int) -> tuple[tuple, list, list]:
        consts: list = []
        indices: list = []
        shape = []
        for _, kind, x in body:
            if kind == "op":
                v = self.vals[x]
                shape.append(("op", v.op, tuple(self._descr(a, seg, consts, indices) for a in v.args)))
            else:
                st, dest = x
                if dest[0] == "out":
                    indices.append(st.nz)
                shape.append(("st", dest, self._descr(st.val, seg, consts, indices)))
        return tuple(shape), consts, indices

    # -------------------------------------------------------------------------------------- arrays
    def _array_of(self, key: tuple) -> tuple | None:
        """The allocated array behind a stage output, a stored stage input or a kept value; None for the
        kernel's own input arrays. A reversal is a view of its input; an in-place transform its input's."""
        if key[0] == "y":
            s = key[1]
            if self.stages[s].kind == "reverse" or s in self.in_place:
                if s in self.alias:
                    return self._array_of(self.alias[s]) if self.alias[s][0] == "y" else None
                return ("v", self.source[s])
        return key

    def _arrays(self) -> None:
        readers: dict[int, int] = {}
        for s, src in self.source.items():
            readers[src] = readers.get(src, 0) + 1
        self.in_place = {s for s, st in enumerate(self.stages)
                         if st.kind == "fwht" and self.source.get(s) == s and readers[s] == 1}
        life: dict[tuple, list[int]] = {}

        def use(key: tuple, t: int) -> None:
            key = self._array_of(key)
            if key is not None:
                span = life.setdefault(key, [t, t])
                span[0], span[1] = min(span[0], t), max(span[1], t)

        for s, st in enumerate(self.stages):
            if st.kind not in ("reverse", "sum"):
                use(("y", s), 2 * s + 1)
            if s in self.alias:
                if self.alias[s][0] == "y":
                    use(self.alias[s], 2 * s + 1)
            else:
                use(("v", self.source[s]), 2 * s + 1)
        for seg, shape in enumerate(self.shapes):
            for item in shape:
                if item[0] == "st" and item[1][0] == "v":
                    use(item[1], 2 * seg)
                for d in (item[2] if item[0] == "op" else (item[2],)):
                    if d[0] == "prev":
                        use(("t", d[1], d[2]), 2 * d[1])
                        use(("t", d[1], d[2]), 2 * seg)
                    elif d[0] == "y":
                        use(d, 2 * seg)
        self.kept = {(k[1], k[2]) for k in life if k[0] == "t"}
        free_at: list[int] = []
        self.array: dict[tuple, str] = {}
        for key, (start, end) in sorted(life.items(), key=lambda kv: (kv[1][0], str(kv[0]))):
            slot = next((j for j, f in enumerate(free_at) if f < start), None)
            if slot is None:
                slot = len(free_at)
                free_at.append(end)
            free_at[slot] = end
            self.array[key] = f"w{slot}"
        self.n_arrays = len(free_at)

    # ---------------------------------------------------------------------------------------- text
    def _access(self, d: tuple, idx: str) -> str:
        """Element idx of an input ('in', i, base), a stage output ('y', s), a table ('p', m); a sum."""
        kind = d[0]
        if kind == "in":
            self.read.add(d[1])
            name, base = self.in_names[d[1]], d[2]
            return f"{name}[{base} + {idx}]" if base else f"{name}[{idx}]"
        if kind == "p":
            return f"{self.tables.table(self.params[d[1]][1])}[{idx}]"
        if kind == "sum":
            return f"s{d[1]}"
        s = d[1]
        if self.stages[s].kind == "reverse":
            return self._stage_input(s, f"{self.n - 1} - {idx}" if " " not in idx else f"{self.n - 1} - ({idx})")
        if self.stages[s].kind == "lu_product":
            idx = f"qi{s}[{idx}]"                   # y[p[i]] = (L U v)[i]
        return f"{self.array[self._array_of(d)]}[{idx}]"

    def _stage_input(self, s: int, idx: str) -> str:
        if s in self.alias:
            return self._access(self.alias[s], idx)
        return f"{self.array[('v', self.source[s])]}[{idx}]"

    def _literal(self, value: float, const: dict) -> str:
        text = real_literal(value, self.real)
        const[text] = float(value) if self.real == "double" else float(np.float32(value))   # as written
        return text

    def _operand(self, d: tuple, names: list, consts, indices, const: dict) -> str:
        kind = d[0]
        if kind == "c":
            values = next(consts)
            if len({real_literal(v, self.real) for v in values}) == 1:      # one value in the real type
                return self._literal(values[0], const)
            text = f"{self.tables.table(values)}[k]"
            const[text] = 1.0 if all(v != 0 for v in values) else 0.0    # only its being non-zero is read
            return text
        if kind == "in":
            self.read.add(d[1])
            return element(self.in_names[d[1]], next(indices))
        if kind == "z":
            return f"z{d[1]}"
        if kind == "loc":
            return names[d[1]]
        if kind == "prev":
            return f"{self.array[('t', d[1], d[2])]}[k]"
        return self._access(d, "k")

    def _scalar_operand(self, u: int, const: dict) -> str:
        v = self.vals[u]
        if v.kind == "const":
            return self._literal(v.ref[0], const)
        return self._access(self._descr(u, -1, [], []), "k") if v.kind == "in" else f"z{u}"

    def kernel(self, carried: tuple[str, ...]) -> Kernel:
        for seg in range(self.n_seg):
            self._scalars(seg)
            self._segment(seg)
            if seg < len(self.stages):
                self._stage(seg)
        head = [f"(void){name};" for i, name in enumerate(self.in_names) if i not in self.read]
        head += [f"int {v};" for v in ("k", "h", "i", "j") if v in self.loops]
        head += [f"{self.ctype} w{j}[{self.n}];" for j in range(self.n_arrays)]
        lines = [*"\n".join(self.tables.decls).splitlines(), *head, *self.lines]
        return Kernel(body="\n".join("    " + line for line in lines), operations=self.ops, calls=self.calls,
                      carried=carried, loops=True)

    def _count(self, op: int, times: int) -> None:
        if op in _ARITH:
            self.ops += times
        else:
            self.calls += times

    def _scalars(self, seg: int) -> None:
        const: dict[str, float] = {}
        for _, kind, x in self.scalars[seg]:
            if kind == "op":
                v = self.vals[x]
                args = [self._scalar_operand(a, const) for a in v.args]
                self.lines.append(f"const {self.ctype} z{x} = {_expression(v.op, args, const, self.real)};")
                self._count(v.op, 1)
            else:
                st, dest = x
                self.lines.append(f"{self.out_names[dest[1]]}[0] = {self._scalar_operand(st.val, const)};")

    def _segment(self, seg: int) -> None:
        shape = self.shapes[seg]
        if not shape:
            return
        self.loops.add("k")
        consts, indices = iter(self.consts[seg]), iter(self.indices[seg])
        const: dict[str, float] = {}
        names: list[str] = []
        seen: dict[tuple, str] = {}
        body: list[str] = []
        for p, item in enumerate(shape):
            if item[0] == "st":
                dest = item[1]
                target = (element(self.out_names[dest[1]], next(indices)) if dest[0] == "out"
                          else f"{self.array[dest]}[k]")
                body.append(f"{target} = {self._operand(item[2], names, consts, indices, const)};")
                names.append("")
                continue
            _, op, descr = item
            args = [self._operand(d, names, consts, indices, const) for d in descr]
            key = (op, *(sorted(args[:2]) if op in _COMMUTATIVE else args)) if op in _REUSED else None
            if key in seen:
                names.append(seen[key])
            else:
                name = f"v{seg}_{p}"
                body.append(f"const {self.ctype} {name} = {_expression(op, args, const, self.real)};")
                self._count(op, self.n)
                names.append(name)
                if key is not None:
                    seen[key] = name
            if (seg, p) in self.kept:
                body.append(f"{self.array[('t', seg, p)]}[k] = {names[-1]};")
        self.lines += [f"for (k = 0; k < {self.n}; k++) {{", *("    " + b for b in body), "}"]

    def _stage(self, s: int) -> None:
        st, n, ctype = self.stages[s], self.n, self.ctype
        zero = real_literal(0.0, self.real)
        if st.kind == "reverse":
            return                                   # read through its index
        if st.kind == "sum":
            self.loops.add("k")
            self.lines += [f"{ctype} s{s} = {self._stage_input(s, '0')};", f"for (k = 1; k < {n}; k++) {{",
                           f"    s{s} = s{s} + {self._stage_input(s, 'k')};", "}"]
            self.ops += n - 1
            return
        dst = self.array[self._array_of(("y", s))]
        if st.kind == "fwht":
            self.loops.update("ij")
            src = None if s in self.in_place else (lambda idx: self._stage_input(s, idx))   # its first pass reads it
            self.lines += fwht_lines(dst, n, ctype, src)
            self.ops += n * (n.bit_length() - 1)
            return
        self.loops.update("ij")
        src = lambda idx: self._stage_input(s, idx)          # noqa: E731
        if st.factor is not None:
            lines, ops, perm = lu_lines(st.kind, st.factor, s, self.tables.table(st.factor.packed.ravel(), prefix="m"),
                                        dst, src, ctype, zero)
            self.tables.decls.append(perm)
        else:
            if st.dense:
                table = self.tables.table(st.matrix.ravel(), prefix="m")
            else:
                table = self.tables.table(st.matrix[st.matrix != 0], prefix="m")
                self.tables.decls += sparse_index_tables(st.matrix, s)
            lines, ops = matrix_lines(st.matrix, st.dense, s, table, dst, src, ctype, zero)
        self.lines += lines
        self.ops += ops
