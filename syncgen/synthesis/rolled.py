"""C loops for many axes: a staged law (`staged`) as one loop body per segment over constant tables.

The template's SX function reads the kernel's inputs, each stage's output and the coefficient
tables, and writes the kernel's outputs and each stage's input. `walk` reads its instructions into
values, each with the axis it belongs to (element k of an input, a stage's output or a table; an
operation takes its operands' axis) and the earliest segment it can be computed in (segment L runs
after stages 0..L-1). `loops.emit` writes the C from them.

`Template.reference()` is the design's reference step: the same values evaluated again as SX with the
stages computed (`staged.evaluate`) and the tables' numbers in place of their symbols, with CasADi's
on-the-fly simplification off so that every operation of the loops is an operation of the reference
(CasADi folds c (d x) into (c d) x, which the loops do not).
"""

from __future__ import annotations

from contextlib import contextmanager, nullcontext
import functools
from dataclasses import dataclass, field

import casadi as ca

from . import staged

MIXED = -1          # the axis of a value that mixes axes (outside a stage): the template does not roll


@dataclass
class Val:
    kind: str                   # in | const | op
    axis: int | None            # None: the same for every axis (a constant, a sum); MIXED
    level: int                  # the earliest segment
    at: int                     # instruction index
    op: int = -1
    args: tuple = ()
    ref: tuple = ()             # in: (source, index, nz), source 'in', 'y', 'p' or 'sum'; const: (value,)


@dataclass
class Store:
    at: int
    out: int                    # output index of the template (named outputs, then stage inputs)
    nz: int
    val: int


@contextmanager
def _no_simplification():
    previous = ca.GlobalOptions.getSimplificationOnTheFly()
    ca.GlobalOptions.setSimplificationOnTheFly(False)
    try:
        yield
    finally:
        ca.GlobalOptions.setSimplificationOnTheFly(previous)


def as_built(template: "Template | None"):
    """For a staged law (a template): CasADi's simplification off, so that a function composed from the
    reference by calling it (the step, the count path, the supervised step) keeps its operations.
    Otherwise nothing changes."""
    return _no_simplification() if template is not None else nullcontext()


@dataclass
class Template:
    """The named inputs and outputs of a kernel as SX, and the staged builder they were made with."""
    inputs: list
    outputs: list
    builder: staged.Builder | None = None          # None: a kernel without stages (the estimator)
    _walked: dict = field(default_factory=dict, repr=False)

    @classmethod
    def of(cls, fun: ca.Function) -> "Template":
        inputs = fun.sx_in()
        return cls(inputs, fun.call(inputs))

    @property
    def stages(self) -> list[staged.Stage]:
        return self.builder.stages if self.builder is not None else []

    @property
    def params(self) -> list:
        return self.builder.params if self.builder is not None else []

    @functools.cached_property
    def function(self) -> ca.Function:
        return ca.Function("template", [*self.inputs, *(s.y for s in self.stages), *(p for p, _ in self.params)],
                           [*self.outputs, *(s.v for s in self.stages)])

    def walk(self, n: int) -> tuple[ca.Function, list[Val], list[Store]]:
        """`walk` of the template function for n axes, once (the reference and the loops read the same)."""
        if self._walked.get(n) is None:
            self._walked[n] = walk(self.function, n, len(self.inputs), len(self.outputs), self.stages)
        return (self.function, *self._walked[n])

    def reference(self, n: int) -> list[ca.SX]:
        """The named outputs with the stages evaluated and the tables' values in (see the docstring)."""
        fun, vals, stores = self.walk(n)
        n_out = len(self.outputs)
        if not all(fun.sparsity_out(o).is_dense() for o in range(fun.n_out())):
            raise ValueError("a staged law's outputs and stage inputs must be dense vectors")
        memo: list = [None] * len(vals)
        stage_in: dict[int, dict[int, int]] = {}
        for st in stores:
            if st.out >= n_out:
                stage_in.setdefault(st.out - n_out, {})[st.nz] = st.val
        stage_out: list[list] = []
        with _no_simplification():
            for s, stage in enumerate(self.stages):
                elems = stage_in[s]
                stage_out.append(staged.evaluate(stage, [self._value(elems[k], vals, memo, stage_out)
                                                         for k in range(len(elems))]))
            outs = [[ca.SX(0)] * fun.nnz_out(o) for o in range(n_out)]
            for st in stores:
                if st.out < n_out:
                    outs[st.out][st.nz] = self._value(st.val, vals, memo, stage_out)
        return [ca.vertcat(*o) for o in outs]

    def _value(self, root: int, vals: list[Val], memo: list, stage_out: list) -> ca.SX:
        """Value `root` as SX (depth first, iteratively; a stage's output once the stage is evaluated)."""
        stack = [root]
        while stack:
            i = stack[-1]
            if memo[i] is not None:
                stack.pop()
                continue
            v = vals[i]
            if v.kind == "const":
                memo[i] = ca.SX(v.ref[0])
            elif v.kind == "in":
                src, idx, nz = v.ref
                memo[i] = {"in": lambda: self.inputs[idx][nz], "y": lambda: stage_out[idx][nz],
                           "sum": lambda: stage_out[idx][0], "p": lambda: ca.SX(self.params[idx][1][nz])}[src]()
            else:
                pending = [a for a in v.args if memo[a] is None]
                if pending:
                    stack.extend(pending)
                    continue
                args = [memo[a] for a in v.args]
                memo[i] = ca.SX.binary(v.op, *args) if len(args) == 2 else ca.SX.unary(v.op, args[0])
            stack.pop()
        return memo[root]


def walk(fun: ca.Function, n: int, n_in: int, n_out: int, stages: list) -> tuple[list[Val], list[Store]]:
    """The template function's values (axis, earliest segment) and output stores, in instruction order.

    An element of an input or output of n entries belongs to axis nz; of a stage's output or a table, to
    axis nz; an operation to its operands' axis. Elements of the longer arrays (the estimator's states,
    several per axis) take the axis of the values they are computed with: the values are joined into
    classes (union-find) and each class takes the axis its members are pinned to; a class pinned to two
    axes is MIXED."""
    n_stage = len(stages)
    vals: list[Val] = []
    regs: dict[int, int] = {}
    stores: list[Store] = []
    parent: list[int] = []
    pin: dict[int, int] = {}

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def pin_to(i: int, axis: int) -> None:
        r = find(i)
        pin[r] = axis if pin.get(r, axis) == axis else MIXED

    def join(a: int, b: int) -> None:
        ra, rb = find(a), find(b)
        if ra != rb:
            parent[rb] = ra
            if rb in pin:
                pin_to(ra, pin.pop(rb))

    for k in range(fun.n_instructions()):
        op = fun.instruction_id(k)
        out = fun.instruction_output(k)
        arg = fun.instruction_input(k)
        axis = None
        if op == ca.OP_INPUT:
            i, nz = arg
            if i < n_in:
                val, axis = Val("in", 0, 0, k, ref=("in", i, nz)), nz if fun.nnz_in(i) == n else -2
            elif i < n_in + n_stage:
                s = i - n_in
                scalar = stages[s].kind == "sum"
                val = Val("in", None if scalar else 0, s + 1, k, ref=("sum" if scalar else "y", s, nz))
                axis = None if scalar else nz
            else:
                val, axis = Val("in", 0, 0, k, ref=("p", i - n_in - n_stage, nz)), nz
        elif op == ca.OP_CONST:
            val = Val("const", None, 0, k, ref=(fun.instruction_constant(k),))
        elif op == ca.OP_ASSIGN:
            regs[out[0]] = regs[arg[0]]
            continue
        elif op == ca.OP_OUTPUT:
            stores.append(Store(k, out[0], out[1], regs[arg[0]]))
            if out[0] >= n_out or fun.nnz_out(out[0]) == n:
                if vals[regs[arg[0]]].axis is not None:
                    pin_to(regs[arg[0]], out[1])
            continue
        else:
            args = tuple(regs[r] for r in arg)
            classed = [a for a in args if vals[a].axis is not None]
            val = Val("op", 0 if classed else None, max((vals[a].level for a in args), default=0), k,
                      op=op, args=args)
        parent.append(len(vals))
        if val.axis is not None:
            if axis is not None and axis >= 0:
                pin_to(len(vals), axis)
            for a in (val.args if val.kind == "op" else ()):
                if vals[a].axis is not None:
                    join(a, len(vals))
        regs[out[0]] = len(vals)
        vals.append(val)
    for i, v in enumerate(vals):
        if v.axis is not None:
            v.axis = pin.get(find(i), MIXED)
    return vals, stores
