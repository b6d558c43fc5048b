"""The emitter's finiteness analysis: which inputs a test of one output covers."""

import math

import casadi as ca
import numpy as np
import pytest

from syncgen.synthesis import cemit


def _carried(expr_of):
    x = ca.SX.sym("x", 2)
    y = ca.SX.sym("y", 1)
    f = ca.Function("f", [x, y], [expr_of(x, y)])
    return cemit.carried_inputs(f, 0)


@pytest.mark.parametrize("name,expr,expected", [
    ("sum", lambda x, y: x[0] + 2 * x[1] - y, [[True, True], [True]]),
    ("product with a state that may be zero", lambda x, y: x[0] * y, [[True, False], [True]]),
    ("sin, sqrt, abs, log", lambda x, y: ca.sin(x[0]) + ca.sqrt(ca.fabs(x[1])) * ca.log(y), [[True, True], [True]]),
    ("division: numerator only", lambda x, y: x[0] / y, [[True, False], [False]]),
    ("positive constant power", lambda x, y: x[0] ** 0.5 + y, [[True, False], [True]]),
    ("negative constant power", lambda x, y: x[0] ** -2 + y, [[False, False], [True]]),
    ("tanh, atan, exp map infinity to finite", lambda x, y: ca.tanh(x[0]) + ca.atan(x[1]) + ca.exp(y),
     [[False, False], [False]]),
    ("saturation and selection", lambda x, y: ca.fmin(ca.fmax(x[0], -1), 1) + ca.if_else(y > 0, x[1], 0),
     [[False, False], [False]]),
])
def test_carried_inputs(name, expr, expected):
    assert _carried(expr) == expected


@pytest.mark.parametrize("name,expr", [
    ("sum", lambda x, y: x[0] + 2 * x[1] - y),
    ("sin, sqrt, abs, log", lambda x, y: ca.sin(x[0]) + ca.sqrt(ca.fabs(x[1])) * ca.log(y)),
    ("division", lambda x, y: x[0] / y + x[1] ** 0.5),
    ("mixed", lambda x, y: ca.tanh(x[0]) * x[1] + ca.fmax(y, 0) + x[0] / (1 + x[1] ** 2)),
])
def test_every_claimed_input_really_makes_the_output_non_finite(name, expr):
    """The property itself, on numbers: a non-finite value in an element the analysis calls carried
    gives a non-finite output, whatever finite or non-finite values the other elements hold."""
    x = ca.SX.sym("x", 2)
    y = ca.SX.sym("y", 1)
    f = ca.Function("f", [x, y], [expr(x, y)])
    carried = [k for k, c in enumerate(sum(cemit.carried_inputs(f, 0), [])) if c]
    assert carried
    rng = np.random.default_rng(1)
    specials = [math.nan, math.inf, -math.inf, 0.0, 1.0, -1.0]
    for _ in range(300):
        v = rng.choice(specials + list(rng.normal(0, 3, 6)), 3)
        k = int(rng.choice(carried))
        v[k] = rng.choice([math.nan, math.inf, -math.inf])
        out = float(f(v[:2], v[2:]))
        assert not math.isfinite(out), (v, out)


def test_a_positive_exponent_that_float_rounds_to_zero_does_not_carry():
    """pow(x, 1e-50) is powf(x, 0.0f) in float: 1 for a NaN x."""
    x = ca.SX.sym("x", 1)
    f = ca.Function("f", [x], [x ** 1e-50])
    assert cemit.carried_inputs(f, 0, "double") == [[True]]
    assert cemit.carried_inputs(f, 0, "float") == [[False]]
