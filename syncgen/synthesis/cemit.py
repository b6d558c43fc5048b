"""C text of a CasADi SX function: straight-line C99 with typed literals and no runtime.

CasADi's CodeGenerator emits `casadi_int` (long long), double-only math helpers and a work
array API; a controller step wants none of that. This emitter walks the SX algorithm
(`Function.instruction_*`) and writes one `const` local per operation, inputs and constants
inlined, with `f`-suffixed literals and the `f` math functions when the real type is float.
A division or library call whose operator and operands repeat an earlier one (CasADi's SX graph
keeps such duplicates) reuses that local instead: the same value, every emitted operation being a
pure function of its operands (a * b and b * a are the same IEEE value, so the operands of
commutative operators match in either order). Cheap duplicates (+ - *) are recomputed: in a
straight-line kernel of thousands of statements the reused value would be spilled to the stack and
reloaded, which measured slower than the one instruction it saves.
fmin/fmax against a non-zero constant become a comparison, with exactly the library's result.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from ..emit.ctext import real_literal


_BINARY = {ca.OP_ADD: "{0} + {1}", ca.OP_SUB: "{0} - {1}", ca.OP_MUL: "{0} * {1}", ca.OP_DIV: "{0} / {1}",
           ca.OP_LT: "{0} < {1}", ca.OP_LE: "{0} <= {1}", ca.OP_EQ: "{0} == {1}", ca.OP_NE: "{0} != {1}",
           ca.OP_AND: "({0} != {z}) && ({1} != {z})", ca.OP_OR: "({0} != {z}) || ({1} != {z})"}
_BOOLEAN = {ca.OP_LT, ca.OP_LE, ca.OP_EQ, ca.OP_NE, ca.OP_AND, ca.OP_OR, ca.OP_NOT}
_FUNC1 = {ca.OP_EXP: "exp", ca.OP_LOG: "log", ca.OP_SQRT: "sqrt", ca.OP_SIN: "sin", ca.OP_COS: "cos",
          ca.OP_TAN: "tan", ca.OP_ASIN: "asin", ca.OP_ACOS: "acos", ca.OP_ATAN: "atan", ca.OP_FLOOR: "floor",
          ca.OP_CEIL: "ceil", ca.OP_FABS: "fabs", ca.OP_ERF: "erf", ca.OP_SINH: "sinh", ca.OP_COSH: "cosh",
          ca.OP_TANH: "tanh", ca.OP_LOG1P: "log1p", ca.OP_EXPM1: "expm1"}
_FUNC2 = {ca.OP_POW: "pow", ca.OP_CONSTPOW: "pow", ca.OP_FMOD: "fmod", ca.OP_FMIN: "fmin", ca.OP_FMAX: "fmax",
          ca.OP_ATAN2: "atan2", ca.OP_COPYSIGN: "copysign", ca.OP_HYPOT: "hypot"}
_BINARY_OPS = {ca.OP_ADD, ca.OP_SUB, ca.OP_MUL}
_ARITH = {ca.OP_ADD, ca.OP_SUB, ca.OP_MUL, ca.OP_DIV, ca.OP_NEG, ca.OP_SQ, ca.OP_TWICE, ca.OP_INV}
_COMMUTATIVE = {ca.OP_ADD, ca.OP_MUL, ca.OP_EQ, ca.OP_NE, ca.OP_AND, ca.OP_OR}   # exactly, in IEEE arithmetic
_REUSED = ({ca.OP_DIV, ca.OP_INV} | set(_FUNC1) | set(_FUNC2)) - {ca.OP_FABS, ca.OP_FMIN, ca.OP_FMAX, ca.OP_COPYSIGN}


# Operators whose result is not finite whenever one operand is not (whatever the other operand,
# finite or not): inf + x is inf or NaN, inf * 0 is NaN, sqrt(-inf) is NaN, sin(inf) is NaN.
# Division carries only its numerator (x / inf is 0), pow(x, c) only its base and only for a
# constant c > 0 (pow(NaN, 0) is 1). exp, tanh, atan, fmin, fmax, comparisons and selections
# can map a non-finite operand to a finite result.
_CARRY_ALL = {ca.OP_ADD, ca.OP_SUB, ca.OP_MUL, ca.OP_NEG, ca.OP_SQ, ca.OP_TWICE, ca.OP_FABS, ca.OP_SQRT,
              ca.OP_LOG, ca.OP_LOG1P, ca.OP_SIN, ca.OP_COS, ca.OP_TAN, ca.OP_ASIN, ca.OP_ACOS, ca.OP_SINH,
              ca.OP_COSH, ca.OP_ASSIGN}


@dataclass(frozen=True)
class Kernel:
    """The C body of one function: statements that read the input arrays and write the outputs."""
    body: str                 # C statements, indented by four spaces
    operations: int           # arithmetic operations executed (+ - * / and negation)
    calls: int                # math-library calls and comparisons
    carried: tuple[str, ...] = ()   # inputs whose every element carries non-finiteness into `check`
    loops: bool = False             # written as loops over the axes (loops.py), not straight-line

    @property
    def form(self) -> str:
        """What the generated file calls this code."""
        return "loops over the axes" if self.loops else "straight-line code"


def carried_inputs(fun: ca.Function, output: int, real: str = "double") -> list[list[bool]]:
    """For each input element of `fun`: does a non-finite value there make output `output` non-finite?

    True for element (i, k) when the value flows into some element of that output along a path of
    operators that carry non-finiteness (`_CARRY_ALL`, a division's numerator, the base of a
    constant power that is positive as written in `real`), whatever the other inputs are. The
    wrapper need not test such an input for finiteness itself: testing the output catches it. A
    conservative analysis: False means only that no such path was proved.
    """
    sets: dict[int, int] = {}                  # register -> bit set of the input elements it carries
    offset = [0]
    for i in range(fun.n_in()):
        offset.append(offset[-1] + fun.nnz_in(i))
    const: dict[int, float] = {}
    reached = 0
    for k in range(fun.n_instructions()):
        op = fun.instruction_id(k)
        out = fun.instruction_output(k)
        arg = fun.instruction_input(k)
        if op == ca.OP_INPUT:
            sets[out[0]] = 1 << (offset[arg[0]] + arg[1])
        elif op == ca.OP_CONST:
            value = fun.instruction_constant(k)          # as the C literal has it: 1e-50 is 0.0f in float
            const[out[0]] = float(np.float32(value)) if real == "float" else value
            sets[out[0]] = 0
        elif op == ca.OP_OUTPUT:
            if out[0] == output:
                reached |= sets[arg[0]]
        elif op in _CARRY_ALL:
            carried = 0                        # registers are reused: read every operand first
            for a in arg[:2] if op in _BINARY_OPS else arg[:1]:
                carried |= sets[a]
            sets[out[0]] = carried
        elif op == ca.OP_DIV:
            sets[out[0]] = sets[arg[0]]
        elif op == ca.OP_CONSTPOW and const.get(arg[1], 0.0) > 0.0:
            sets[out[0]] = sets[arg[0]]
        else:
            sets[out[0]] = 0
        if op not in (ca.OP_CONST, ca.OP_OUTPUT):
            const.pop(out[0], None)            # the register no longer holds that constant
    return [[bool(reached >> (offset[i] + k) & 1) for k in range(fun.nnz_in(i))] for i in range(fun.n_in())]


@lru_cache(maxsize=None)
def _words(real: str) -> tuple[str, str, str, str]:
    """The math-function suffix and the literals 0, 1 and 2 in `real`."""
    return ("f" if real == "float" else "", *(real_literal(v, real) for v in (0.0, 1.0, 2.0)))


def _expression(op: int, arg: list[str], const: dict[str, float], real: str) -> str:
    """The C expression of one operation on the operand texts `arg` (`const`: literal -> value)."""
    suffix, zero, one, two = _words(real)
    if op in _BINARY:
        expr = _BINARY[op].format(*arg, z=zero)
    elif op == ca.OP_NEG:
        expr = f"-{arg[0]}"
    elif op == ca.OP_SQ:
        expr = f"{arg[0]} * {arg[0]}"
    elif op == ca.OP_TWICE:
        expr = f"{two} * {arg[0]}"
    elif op == ca.OP_INV:
        expr = f"{one} / {arg[0]}"
    elif op == ca.OP_NOT:
        expr = f"!({arg[0]} != {zero})"
    elif op == ca.OP_SIGN:
        expr = f"({arg[0]} > {zero}) ? {one} : (({arg[0]} < {zero}) ? -{one} : {zero})"
    elif op == ca.OP_IF_ELSE_ZERO:
        expr = f"({arg[0]} != {zero}) ? {arg[1]} : {zero}"
    elif op in _FUNC1:
        expr = f"{_FUNC1[op]}{suffix}({arg[0]})"
    elif op in (ca.OP_FMIN, ca.OP_FMAX) and (const.get(arg[1], 0.0) != 0.0 or const.get(arg[0], 0.0) != 0.0):
        # against a non-zero constant c, fmax(x, c) is exactly (x > c) ? x : c (a NaN x gives c, as
        # fmax does; no signed-zero tie is possible): no library call, which would also force every
        # live value out of the registers
        x, c = (arg[0], arg[1]) if const.get(arg[1], 0.0) != 0.0 else (arg[1], arg[0])
        expr = f"({x} {'>' if op == ca.OP_FMAX else '<'} {c}) ? {x} : {c}"
    elif op in _FUNC2:
        expr = f"{_FUNC2[op]}{suffix}({arg[0]}, {arg[1]})"
    else:
        raise NotImplementedError(f"CasADi operation {op} has no C emitter")
    if op in _BOOLEAN:
        expr = f"({expr}) ? {one} : {zero}"
    return expr


def carried_names(fun: ca.Function, inputs: list[str], outputs: list[str], check: str | None,
                   real: str) -> tuple[str, ...]:
    """The inputs whose every element a finiteness test of output `check` covers (none without one)."""
    if check is None:
        return ()
    flags = carried_inputs(fun, outputs.index(check), real)
    return tuple(name for name, f in zip(inputs, flags) if f and all(f))


def emit(fun: ca.Function, inputs: list[str], outputs: list[str], real: str, ctype: str,
         prefix: str = "v", check: str | None = None) -> Kernel:
    """Straight-line C for `fun`: input i is read as `inputs[i][k]`, output i written to `outputs[i][k]`.

    With `check` (an output's name), `Kernel.carried` names the inputs that `carried_inputs` proves
    covered by a finiteness test of that output."""
    regs: dict[int, str] = {}
    seen: dict[tuple, str] = {}          # (operator, operands) -> the local that holds it
    const: dict[str, float] = {}         # literal text -> its value
    lines: list[str] = []
    ops = calls = 0
    count = 0
    read: set[int] = set()
    for k in range(fun.n_instructions()):
        op = fun.instruction_id(k)
        out = fun.instruction_output(k)
        arg = [regs.get(i, "") for i in fun.instruction_input(k)]
        if op == ca.OP_INPUT:
            i, nz = fun.instruction_input(k)
            regs[out[0]] = f"{inputs[i]}[{nz}]"
            read.add(i)
            continue
        if op == ca.OP_CONST:
            regs[out[0]] = real_literal(fun.instruction_constant(k), real)
            value = fun.instruction_constant(k)
            const[regs[out[0]]] = float(np.float32(value)) if real == "float" else float(value)   # as written
            continue
        if op == ca.OP_ASSIGN:
            regs[out[0]] = arg[0]
            continue
        if op == ca.OP_OUTPUT:
            o, nz = out
            lines.append(f"{outputs[o]}[{nz}] = {regs[fun.instruction_input(k)[0]]};")
            continue
        key = (op, *(sorted(arg[:2]) if op in _COMMUTATIVE else arg)) if op in _REUSED else None
        if key in seen:
            regs[out[0]] = seen[key]
            continue
        expr = _expression(op, arg, const, real)
        if op in _ARITH:
            ops += 1
        else:
            calls += 1
        name = f"{prefix}{count}"
        count += 1
        lines.append(f"const {ctype} {name} = {expr};")
        regs[out[0]] = name
        if key is not None:
            seen[key] = name
    # an input the function does not read (the supervisor's counts moved without a count_jump limit) is
    # still a parameter of the kernel: say it is unused on purpose (-Wunused-parameter)
    lines = [f"(void){name};" for i, name in enumerate(inputs) if i not in read] + lines
    body = "\n".join("    " + line for line in lines)
    return Kernel(body=body, operations=ops, calls=calls, carried=carried_names(fun, inputs, outputs, check, real))
