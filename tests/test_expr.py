"""The task-function expression language (syncgen.synthesis.expr): correct values, and no way out of the sandbox."""

from __future__ import annotations

import re

import casadi
import numpy as np
import pytest

from syncgen.errors import SpecError
from syncgen.synthesis.expr import MAX_DEPTH, MAX_LENGTH, MAX_TOKENS, parse

NAMES = ("q1", "q2")
CONSTANTS = {"l1": 0.7, "l2": 0.45, "N": 100.0}
PATH = "task.h[0]"

# (expression, the same formula in numpy over q1, q2, l1, l2)
VALID = [
    ("l1*cos(q1) + l2*cos(q1 + q2)", lambda q1, q2, l1, l2: l1 * np.cos(q1) + l2 * np.cos(q1 + q2)),
    ("l1*sin(q1) + l2*sin(q1 + q2)", lambda q1, q2, l1, l2: l1 * np.sin(q1) + l2 * np.sin(q1 + q2)),
    ("-q1^2", lambda q1, q2, l1, l2: -(q1 ** 2)),
    ("-q1**2", lambda q1, q2, l1, l2: -(q1 ** 2)),
    ("2^3^2", lambda q1, q2, l1, l2: 512.0 + 0 * q1),
    ("2**3**2", lambda q1, q2, l1, l2: 2.0 ** 9 + 0 * q1),
    ("(2^3)^2", lambda q1, q2, l1, l2: 64.0 + 0 * q1),
    ("2^-1", lambda q1, q2, l1, l2: 0.5 + 0 * q1),
    ("atan2(q2, q1)", lambda q1, q2, l1, l2: np.arctan2(q2, q1)),
    ("abs(-q1)", lambda q1, q2, l1, l2: np.abs(q1)),
    ("1e-3*q1", lambda q1, q2, l1, l2: 1e-3 * q1),
    ("q1 ** 2 / (1 + q2^2)", lambda q1, q2, l1, l2: q1 ** 2 / (1 + q2 ** 2)),
    ("--q1", lambda q1, q2, l1, l2: q1),
    ("-+-q1", lambda q1, q2, l1, l2: q1),
    ("---q1", lambda q1, q2, l1, l2: -q1),
    ("q1 - q2 - 1", lambda q1, q2, l1, l2: (q1 - q2) - 1),
    ("q1 / q2 / 2", lambda q1, q2, l1, l2: (q1 / q2) / 2),
    ("q1 - -q2", lambda q1, q2, l1, l2: q1 + q2),
    ("q1 * -q2", lambda q1, q2, l1, l2: -q1 * q2),
    ("2*q1^2*q2", lambda q1, q2, l1, l2: 2 * q1 ** 2 * q2),
    ("exp(-q1^2/2) * tan(q2/4)", lambda q1, q2, l1, l2: np.exp(-q1 ** 2 / 2) * np.tan(q2 / 4)),
    ("log(1 + q1^2) + sqrt(1 + q2^2)", lambda q1, q2, l1, l2: np.log(1 + q1 ** 2) + np.sqrt(1 + q2 ** 2)),
    ("sqrt((l1*cos(q1))^2 + (l2*sin(q2))^2)",
     lambda q1, q2, l1, l2: np.sqrt((l1 * np.cos(q1)) ** 2 + (l2 * np.sin(q2)) ** 2)),
    ("abs(q1)^q2", lambda q1, q2, l1, l2: np.abs(q1) ** q2),
    ("q1^64", lambda q1, q2, l1, l2: q1 ** 64),
    ("q1^-2", lambda q1, q2, l1, l2: q1 ** -2.0),
    (".5*q1 + 2.*q2 + 1.5E+1 + 3e2", lambda q1, q2, l1, l2: 0.5 * q1 + 2.0 * q2 + 15 + 300),
    ("  q1\t+\nq2  ", lambda q1, q2, l1, l2: q1 + q2),
    ("atan2(l2*sin(q2), l1 + l2*cos(q2))", lambda q1, q2, l1, l2: np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))),
    ("+q1 * (((q2)))", lambda q1, q2, l1, l2: q1 * q2),
    ("42", lambda q1, q2, l1, l2: 42.0 + 0 * q1),
]


def _symbols():
    return {name: casadi.SX.sym(name) for name in NAMES}


@pytest.mark.parametrize("text, reference", VALID, ids=[t for t, _ in VALID])
def test_valid_expressions_match_numpy(text, reference):
    symbols = _symbols()
    x = parse(text, symbols, CONSTANTS, PATH)
    assert isinstance(x, casadi.SX) and x.shape == (1, 1)
    f = casadi.Function("h", [symbols[n] for n in NAMES], [x])
    rng = np.random.default_rng(len(text))
    for _ in range(5):
        q1, q2 = rng.uniform(0.2, 2.0, size=2) * rng.choice([-1, 1], size=2)
        got = float(f(q1, q2))
        want = float(reference(q1, q2, CONSTANTS["l1"], CONSTANTS["l2"]))
        assert got == pytest.approx(want, rel=1e-12, abs=1e-12), (text, q1, q2)


def test_constants_are_inlined():
    symbols = _symbols()
    x = parse("l1*q1", symbols, CONSTANTS, PATH)
    assert casadi.symvar(x)[0].name() == "q1" and len(casadi.symvar(x)) == 1


def test_non_literal_exponent_is_allowed():
    symbols = _symbols()
    x = parse("q1^q2", symbols, {}, PATH)
    assert casadi.depends_on(x, symbols["q2"])


# (expression, the offending token the message must quote)
DEEP_SIN = "sin(" * 40 + "q1" + ")" * 40
BAD = [
    ("q1.__class__", "'.'"),
    ("().__class__.__bases__", "')'"),
    ("__import__('os')", "'__import__'"),
    ("import os", "'import'"),
    ("eval('1')", "'eval'"),
    ("eval(q1)", "'eval'"),
    ("open(q1)", "'open'"),
    ("exec", "'exec'"),
    ("getattr(q1, q2)", "'getattr'"),
    ("pow(q1, 2)", "'pow'"),
    ("q1 + foo", "'foo'"),
    ("q3", "'q3'"),
    ("(q1 + q2", "'('"),
    ("q1 + q2)", "')'"),
    ("((q1)", "'('"),
    ("q1^1e9", "'1e9'"),
    ("q1**100", "'100'"),
    ("q1^-100", "'-100'"),
    ("q1^N", "'N'"),
    ("q1^(10*10)", "'(10*10)'"),
    ("(" * 200 + "q1" + ")" * 200, "'('"),
    (DEEP_SIN, "'('"),
    ("q1" + "^q1" * 40, "'^'"),
    ("1+" * 600 + "1", "'1' at column 1001"),
    ("q1 + " * 500 + "q1", "column 2001"),
    ("lambda: q1", "'lambda'"),
    ("'q1'", '"\'"'),
    ('"q1"', "'\"'"),
    ("q1[0]", "'['"),
    ("q1, q2", "','"),
    ("q1; q2", "';'"),
    ("q1 \\ q2", "'\\\\'"),
    ("q\u00e9 + 1", "'q\u00e9'"),
    ("\u03b81", "'\u03b81'"),
    ("q1 +\u00a0q2", "'\\xa0'"),
    ("1e999", "'1e999'"),
    ("9" * 400, "'999"),
    ("", "column 1"),
    ("   ", "column 1"),
    ("q1 +", "'+'"),
    ("q1 * * q2", "'*'"),
    ("q1 if q2 else 0", "'if'"),
    ("q1 < q2", "'<'"),
    ("q1 = 2", "'='"),
    ("q1 & q2", "'&'"),
    ("q1 | q2", "'|'"),
    ("~q1", "'~'"),
    ("q1 % 2", "'%'"),
    ("q1 // 2", "'/'"),
    ("sin + 1", "'sin'"),
    ("q1(2)", "'q1'"),
    ("l1(2)", "'l1'"),
    ("sin(q1, q2)", "'sin'"),
    ("atan2(q1)", "'atan2'"),
    ("sin()", "'sin'"),
    ("atan2(q1,)", "')'"),
    ("sin q1", "'sin'"),
    ("2q1", "'2q1'"),
    ("1.2.3", "'1.2.3'"),
    ("0x1f", "'0x1f'"),
    ("1e", "'1e'"),
    ("1/0", "'/'"),
    ("q1/(1-1)", "'/'"),
    ("1e300*1e300", "'1e300*1e300'"),
    ("sqrt(-1)", "'sqrt(-1)'"),
    ("log(0)", "'log(0)'"),
    ("q1 q2", "'q2'"),
    ("()", "')'"),
    ("q1 @ q2", "'@'"),
    ("{q1}", "'{'"),
    ("`q1`", "'`'"),
    ("q1 $", "'$'"),
    ("#q1", "'#'"),
    ("q1\x00", "'\\x00'"),
    ("x" * (MAX_LENGTH + 1), "column 2001"),
]


@pytest.mark.parametrize("text, token", BAD, ids=[repr(t[:40]) for t, _ in BAD])
def test_unsafe_or_malformed_expressions_are_located_errors(text, token):
    with pytest.raises(SpecError) as info:
        parse(text, _symbols(), CONSTANTS, PATH, line=7, source="spec.yaml")
    err = info.value
    assert "column" in err.message, err.message
    assert token in err.message, err.message
    assert (err.path, err.line, err.source) == (PATH, 7, "spec.yaml")
    assert str(err).startswith(f"spec.yaml:7: {PATH}: ")


def test_message_examples():
    def message(text):
        with pytest.raises(SpecError) as info:
            parse(text, _symbols(), {"l1": 1.0, "l2": 1.0}, PATH)
        return info.value.message

    assert message("q1 + foo") == "unknown name 'foo' at column 6; names: q1, q2, l1, l2"
    assert message("sin(q1))") == "unbalanced parentheses: ')' at column 8 has no matching '('"
    assert message("q1 + (q2") == "unbalanced parentheses: '(' at column 6 is never closed"
    assert message("q1 +") == "unexpected end of expression after '+' at column 4"
    assert message("q1^1e9").startswith("exponent '1e9' at column 4 is 1e+09: a constant exponent must be at most 64")
    assert message("sin(q1, q2)") == "'sin' at column 1 takes 1 argument, got 2"
    assert message("atan2(q1)") == "'atan2' at column 1 takes 2 arguments, got 1"
    assert message("eval(q1)").startswith("unknown function 'eval' at column 1; functions: sin, cos,")


def test_limits_are_the_documented_ones():
    symbols = _symbols()
    parse("(" * MAX_DEPTH + "q1" + ")" * MAX_DEPTH, symbols, {}, PATH)
    with pytest.raises(SpecError, match="nesting deeper than 32"):
        parse("(" * (MAX_DEPTH + 1) + "q1" + ")" * (MAX_DEPTH + 1), symbols, {}, PATH)
    parse("q1" + "+q1" * ((MAX_TOKENS - 1) // 2), symbols, {}, PATH)
    with pytest.raises(SpecError, match="more than 1000 tokens"):
        parse("q1" + "+q1" * ((MAX_TOKENS + 1) // 2), symbols, {}, PATH)
    parse(" " * (MAX_LENGTH - 2) + "q1", symbols, {}, PATH)
    with pytest.raises(SpecError, match="characters long"):
        parse(" " * (MAX_LENGTH - 1) + "q1", symbols, {}, PATH)


@pytest.mark.parametrize("value", [None, 1, 1.5, b"q1", ["q1"], {"q1": 1}])
def test_non_string_input_is_rejected(value):
    with pytest.raises(SpecError, match="expected an expression string") as info:
        parse(value, _symbols(), {}, PATH)
    assert info.value.path == PATH


def test_no_eval_machinery_in_the_module():
    import inspect

    import syncgen.synthesis.expr as module

    code = inspect.getsource(module)
    assert not re.search(r"(?<![\w.])(eval|exec|compile|__import__|getattr|setattr)\s*\(", code)
    assert not re.search(r"^\s*(import|from)\s+(ast|builtins)\b", code, re.MULTILINE)
