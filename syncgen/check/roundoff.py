"""How far the generated C may honestly differ from the CasADi design: a rounding-error bound.

The C step is the design's SX graph written one operation per statement (cemit), evaluated in the
spec's real type; CasADi evaluates the same graph in double. They differ by rounding alone, and by
how much depends on the graph: an output that is a small difference of large terms (the
equivalent-control observer's state, a synchronization error of axes that move together) carries
the rounding of the large terms. `bounds` walks the graph's instructions once, vectorized over
samples, and propagates for every value a first-order bound on its rounding error in the real type
(running error analysis): each correctly rounded operation adds u |result| (u = 2^-24 in float,
2^-53 in double), library functions a few ulps, float literals their own rounding, and each
operation passes on its operands' errors through its local sensitivity (an interval evaluation at
value +- error for the functions, a Lipschitz constant where that is tighter). A comparison or
branch whose operands are within their errors of the switching point passes on the whole jump.

A correct C step stays within the bound; an emitter bug (a wrong operand, a lost term) is a
difference of the size of the value itself, which the bound does not cover unless the value is
all rounding error.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

UNIT_ROUNDOFF = {"double": 2.0 ** -53, "float": 2.0 ** -24}
UNDERFLOW = {"double": 2.0 ** -1075, "float": 2.0 ** -150}   # the absolute error of a result near zero
LIBM_ULPS = 8          # libm's functions, in units of u (half an ulp): 4-8 ulps (glibc's are within 1-2)

# monotone or convex on every interval of their domain (tan: between its poles, which are tested)
_F1 = {ca.OP_EXP: np.exp, ca.OP_LOG: np.log, ca.OP_SQRT: np.sqrt, ca.OP_TAN: np.tan, ca.OP_ASIN: np.arcsin,
       ca.OP_ACOS: np.arccos, ca.OP_ATAN: np.arctan, ca.OP_SINH: np.sinh, ca.OP_COSH: np.cosh,
       ca.OP_TANH: np.tanh, ca.OP_LOG1P: np.log1p, ca.OP_EXPM1: np.expm1, ca.OP_FABS: np.abs}
_LIPSCHITZ_1 = {ca.OP_SIN: np.sin, ca.OP_COS: np.cos}
_STEP = {ca.OP_FLOOR: np.floor, ca.OP_CEIL: np.ceil, ca.OP_SIGN: np.sign}
_COMPARE = {ca.OP_LT: np.less, ca.OP_LE: np.less_equal, ca.OP_EQ: np.equal, ca.OP_NE: np.not_equal}


def _erf(x):
    """erf elementwise (numpy has none)."""
    from math import erf
    return np.vectorize(erf, otypes=[float])(x)


_ARITHMETIC = {ca.OP_ASSIGN, ca.OP_ADD, ca.OP_SUB, ca.OP_MUL, ca.OP_DIV, ca.OP_INV, ca.OP_NEG, ca.OP_TWICE,
               ca.OP_SQ}
_LOGIC = set(_COMPARE) | {ca.OP_NOT, ca.OP_AND, ca.OP_OR, ca.OP_IF_ELSE_ZERO, ca.OP_FMIN, ca.OP_FMAX}
_LIBRARY2 = {ca.OP_POW, ca.OP_CONSTPOW, ca.OP_HYPOT, ca.OP_ATAN2, ca.OP_COPYSIGN, ca.OP_FMOD}


@dataclass(frozen=True)
class _Real:
    """The real type's rounding: unit roundoff u, underflow eta, and the number of samples."""
    u: float
    eta: float
    samples: int

    def rounded(self, v, e):
        """The rounding of a correctly rounded result v, already off by e."""
        return self.u * (np.abs(v) + e) + self.eta


def _flips(v, e):
    """Can the truth value (v != 0) change within the error?"""
    return (e > 0) & (np.abs(v) <= e)


def _arithmetic(op, a, ea, b, eb, r: _Real):
    """(value, error) of + - * / 1/x -x 2x x^2 and assignment: exact propagation, one rounding."""
    if op == ca.OP_ASSIGN:
        v, e = a, ea
    elif op in (ca.OP_ADD, ca.OP_SUB):
        v = a + b if op == ca.OP_ADD else a - b
        e = ea + eb
        e = e + r.rounded(v, e)
    elif op == ca.OP_MUL:
        v = a * b
        e = np.abs(b) * ea + np.abs(a) * eb + ea * eb
        e = e + r.rounded(v, e)
    elif op == ca.OP_DIV:
        v = a / b
        room = np.abs(b) - eb
        e = np.where(room > 0, (ea + np.abs(v) * eb) / room, np.inf)
        e = e + r.rounded(v, e)
    elif op == ca.OP_INV:
        v = 1.0 / a
        room = np.abs(a) - ea
        e = np.where(room > 0, ea / (np.abs(a) * room), np.inf)
        e = e + r.rounded(v, e)
    elif op == ca.OP_NEG:
        v, e = -a, ea
    elif op == ca.OP_TWICE:
        v, e = 2.0 * a, 2.0 * ea
    else:                                                       # OP_SQ
        v = a * a
        e = 2.0 * np.abs(a) * ea + ea * ea
        e = e + r.rounded(v, e)
    return v, e


def _elementary(op, a, ea, r: _Real):
    """(value, error) of a one-argument library function: monotone or convex, Lipschitz, or a step."""
    if op in _F1 or op == ca.OP_ERF:
        # monotone or convex on any interval of its domain: the extreme deviation from f(a)
        # over [a - ea, a + ea] is at an end
        f = _F1.get(op, _erf)
        v = f(a)
        e = np.maximum(np.abs(f(a + ea) - v), np.abs(f(a - ea) - v))
        if op == ca.OP_TAN:                             # a pole inside the interval: unbounded
            e = np.where(np.floor((a - ea) / np.pi - 0.5) != np.floor((a + ea) / np.pi - 0.5), np.inf, e)
        e = e + (0.0 if op == ca.OP_FABS else LIBM_ULPS) * r.rounded(v, e)
    elif op in _LIPSCHITZ_1:
        v = _LIPSCHITZ_1[op](a)
        e = np.minimum(ea, 2.0)
        e = e + LIBM_ULPS * r.rounded(v, e)
    else:                                                       # _STEP
        f = _STEP[op]
        v = f(a)
        e = np.abs(f(a + ea) - f(a - ea))
    return v, e


def _logic(op, a, ea, b, eb):
    """(value, error) of a comparison, a logical operation, a selection or fmin/fmax: exact, but a
    decision within the operands' errors passes on the whole jump."""
    if op in _COMPARE:
        v = _COMPARE[op](a, b).astype(float)
        e = ((ea + eb > 0) & (np.abs(a - b) <= ea + eb)).astype(float)
    elif op == ca.OP_NOT:
        v, e = (a == 0).astype(float), _flips(a, ea).astype(float)
    elif op in (ca.OP_AND, ca.OP_OR):
        v = ((a != 0) & (b != 0) if op == ca.OP_AND else (a != 0) | (b != 0)).astype(float)
        e = (_flips(a, ea) | _flips(b, eb)).astype(float)
    elif op == ca.OP_IF_ELSE_ZERO:
        v = np.where(a != 0, b, 0.0)
        e = np.where(_flips(a, ea), np.abs(b) + eb, np.where(a != 0, eb, 0.0))
    else:                                                       # OP_FMIN, OP_FMAX
        v = np.fmin(a, b) if op == ca.OP_FMIN else np.fmax(a, b)
        # exact, and 1-Lipschitz in the max norm; where the choice is decided, the chosen error
        a_wins = (a - ea > b + eb) if op == ca.OP_FMAX else (a + ea < b - eb)
        b_wins = (b - eb > a + ea) if op == ca.OP_FMAX else (b + eb < a - ea)
        e = np.where(a_wins, ea, np.where(b_wins, eb, np.maximum(ea, eb)))
    return v, e


def _library2(op, a, ea, b, eb, r: _Real):
    """(value, error) of a two-argument library function: pow, hypot, atan2, copysign, fmod."""
    if op in (ca.OP_POW, ca.OP_CONSTPOW):
        # monotone in each argument where defined: the extremes over the box are at its corners
        v = np.power(a, b)
        e = np.zeros(r.samples)
        for sa in (-1.0, 1.0):
            for sb in (-1.0, 1.0):
                e = np.maximum(e, np.abs(np.power(a + sa * ea, b + sb * eb) - v))
        # a base that may be 0 under a negative exponent: unbounded (the corners miss the pole)
        e = np.where((np.abs(a) <= ea) & (b - eb < 0), np.inf, e)
        e = e + LIBM_ULPS * r.rounded(v, e)
    elif op == ca.OP_HYPOT:
        v = np.hypot(a, b)
        e = ea + eb
        e = e + LIBM_ULPS * r.rounded(v, e)
    elif op == ca.OP_ATAN2:
        v = np.arctan2(a, b)
        room = np.hypot(a, b) - (ea + eb)
        e = np.where(room > 0, (ea + eb) / room, np.inf)
        e = e + np.where((b - eb < 0) & (np.abs(a) <= ea), 2.0 * np.pi, 0.0)   # across the branch cut
        e = e + LIBM_ULPS * r.rounded(v, e)
    elif op == ca.OP_COPYSIGN:
        v = np.copysign(a, b)
        e = np.where(_flips(b, eb), 2.0 * np.abs(a) + ea, ea)
    else:                                                       # OP_FMOD
        v = np.fmod(a, b)
        q = np.trunc(a / b)
        same = np.ones(r.samples, bool)
        for sa in (-1.0, 1.0):
            for sb in (-1.0, 1.0):
                same &= np.trunc((a + sa * ea) / (b + sb * eb)) == q
        e = np.where(same & (np.abs(b) > eb), ea + np.abs(q) * eb, np.inf)
        e = e + r.rounded(v, e)
    return v, e


def _operation(op, a, ea, b, eb, r: _Real):
    """(value, error bound) of one operation on operands a, b known to within ea, eb."""
    if op in _ARITHMETIC:
        return _arithmetic(op, a, ea, b, eb, r)
    if op in _F1 or op == ca.OP_ERF or op in _LIPSCHITZ_1 or op in _STEP:
        return _elementary(op, a, ea, r)
    if op in _LOGIC:
        return _logic(op, a, ea, b, eb)
    if op in _LIBRARY2:
        return _library2(op, a, ea, b, eb, r)
    raise NotImplementedError(f"CasADi operation {op} has no rounding-error rule")


def bounds(fun: ca.Function, args: list[np.ndarray], real: str) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Values (in double) and rounding-error bounds in `real` of every output of `fun`.

    args[i]: (samples, nnz_in(i)), the inputs as the C step receives them (already in its real type,
    so exact). Returns per output (samples, nnz_out(o)) arrays of values and of bounds (inf where no
    finite bound exists, e.g. a division by a value within its error of zero)."""
    samples = args[0].shape[0]
    r = _Real(UNIT_ROUNDOFF[real], UNDERFLOW[real], samples)
    val: dict[int, np.ndarray] = {}
    err: dict[int, np.ndarray] = {}
    out_val = [np.zeros((samples, fun.nnz_out(o))) for o in range(fun.n_out())]
    out_err = [np.zeros((samples, fun.nnz_out(o))) for o in range(fun.n_out())]
    zero = np.zeros(samples)
    with np.errstate(all="ignore"):
        for k in range(fun.n_instructions()):
            op = fun.instruction_id(k)
            o = fun.instruction_output(k)
            i = fun.instruction_input(k)
            if op == ca.OP_INPUT:
                val[o[0]], err[o[0]] = args[i[0]][:, i[1]].astype(float), zero
                continue
            if op == ca.OP_CONST:
                c = fun.instruction_constant(k)
                written = float(np.float32(c)) if real == "float" else c       # the C literal (cemit.real_literal)
                val[o[0]], err[o[0]] = np.full(samples, c), np.full(samples, abs(written - c))
                continue
            if op == ca.OP_OUTPUT:
                out_val[o[0]][:, o[1]], out_err[o[0]][:, o[1]] = val[i[0]], err[i[0]]
                continue
            a, ea = val[i[0]], err[i[0]]
            b, eb = (val[i[1]], err[i[1]]) if len(i) > 1 and i[1] in val else (None, None)
            v, e = _operation(op, a, ea, b, eb, r)
            val[o[0]] = v
            err[o[0]] = np.where(np.isnan(e), np.inf, e)
    return out_val, out_err
