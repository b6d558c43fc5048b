"""The rounding-error bound (roundoff.py) bounds the real rounding error, and is tight enough that
verify's equivalence check fails a C step that is wrong by less than a float's worth of digits."""

from __future__ import annotations

import importlib
import re

import casadi as ca
import numpy as np
import pytest

import syncgen
from syncgen.emit import codegen
from syncgen.check import roundoff

from conftest import ROOT

verify = importlib.import_module("syncgen.check.verify")      # the module (syncgen.verify is the function)

_F32 = {ca.OP_ADD: np.add, ca.OP_SUB: np.subtract, ca.OP_MUL: np.multiply, ca.OP_DIV: np.divide,
        ca.OP_FMIN: np.fmin, ca.OP_FMAX: np.fmax, ca.OP_POW: np.power, ca.OP_CONSTPOW: np.power,
        ca.OP_LT: lambda a, b: (a < b).astype(np.float32), ca.OP_LE: lambda a, b: (a <= b).astype(np.float32),
        ca.OP_EQ: lambda a, b: (a == b).astype(np.float32), ca.OP_NE: lambda a, b: (a != b).astype(np.float32),
        ca.OP_AND: lambda a, b: ((a != 0) & (b != 0)).astype(np.float32),
        ca.OP_OR: lambda a, b: ((a != 0) | (b != 0)).astype(np.float32), ca.OP_ATAN2: np.arctan2}
_F32_1 = {ca.OP_NEG: np.negative, ca.OP_SQ: np.square, ca.OP_TANH: np.tanh, ca.OP_SQRT: np.sqrt,
          ca.OP_FABS: np.abs, ca.OP_SIN: np.sin, ca.OP_COS: np.cos, ca.OP_TAN: np.tan, ca.OP_EXP: np.exp,
          ca.OP_LOG: np.log, ca.OP_FLOOR: np.floor, ca.OP_SIGN: np.sign,
          ca.OP_TWICE: lambda a: np.float32(2) * a, ca.OP_INV: lambda a: np.float32(1) / a,
          ca.OP_NOT: lambda a: (a == 0).astype(np.float32)}


def float32_eval(fun: ca.Function, args: list[np.ndarray]) -> list[np.ndarray]:
    """`fun` evaluated operation by operation in IEEE single precision, as the float C step does."""
    reg: dict[int, np.ndarray] = {}
    outs = [np.zeros((args[0].shape[0], fun.nnz_out(o)), np.float32) for o in range(fun.n_out())]
    with np.errstate(all="ignore"):
        for k in range(fun.n_instructions()):
            op, o, i = fun.instruction_id(k), fun.instruction_output(k), fun.instruction_input(k)
            if op == ca.OP_INPUT:
                reg[o[0]] = args[i[0]][:, i[1]].astype(np.float32)
            elif op == ca.OP_CONST:
                reg[o[0]] = np.full(args[0].shape[0], np.float32(fun.instruction_constant(k)))
            elif op == ca.OP_OUTPUT:
                outs[o[0]][:, o[1]] = reg[i[0]]
            elif op == ca.OP_ASSIGN:
                reg[o[0]] = reg[i[0]]
            elif op == ca.OP_IF_ELSE_ZERO:
                reg[o[0]] = np.where(reg[i[0]] != 0, reg[i[1]], np.float32(0))
            elif op in _F32:
                reg[o[0]] = _F32[op](reg[i[0]], reg[i[1]]).astype(np.float32)
            else:
                reg[o[0]] = _F32_1[op](reg[i[0]]).astype(np.float32)
    return outs


def _check_bound(fun, args):
    values, bounds = roundoff.bounds(fun, args, "float")
    emulated = float32_eval(fun, args)
    ratios = []
    for v, b, f in zip(values, bounds, emulated):
        diff = np.abs(f.astype(float) - v)
        assert np.all(diff <= b), f"float error {diff.max():.3g} beyond its bound"
        with np.errstate(invalid="ignore", divide="ignore"):
            ratios.append(np.max(np.where(diff == 0, 0, diff / b)))
    return max(ratios)


def test_bound_holds_for_a_cancellation():
    """The observer's xi = fhat + g sigma, then fhat = xi - g sigma: the small result carries the
    rounding of the large terms, which a relative tolerance on the result cannot see."""
    x = ca.SX.sym("x", 3)
    g = 2500.0
    xi = x[0] + g * x[1]
    f = ca.Function("f", [x], [ca.vertcat(xi - g * x[1], 0.1 * xi - 250 * x[1] + x[2] / 3)])
    rng = np.random.default_rng(0)
    args = [rng.normal(0, [1e-3, 50, 1], (4000, 3)).astype(np.float32).astype(float)]
    assert _check_bound(f, args) > 0.05            # and the bound is within 20x of the worst error seen


def test_bound_holds_for_functions_and_branches():
    x = ca.SX.sym("x", 3)
    sat = ca.fmin(ca.fmax(x[0] * x[1] - x[2], -2), 2)
    f = ca.Function("f", [x], [ca.vertcat(ca.tanh(x[0] / 0.01), ca.sqrt(x[1] * x[1] + 1e-3), sat,
                                          ca.fabs(x[2]) ** 0.5 * ca.sign(x[2]), ca.if_else(x[0] < x[2], x[1], -x[1]),
                                          ca.sin(100 * x[0]), ca.exp(x[2]) / (1 + x[1] ** 2), ca.cos(3 * x[1]),
                                          ca.tan(x[0]), ca.log(x[1] * x[1] + 0.1), ca.atan2(x[0] - x[1], x[2]),
                                          ca.floor(10 * x[0]), ca.if_else(ca.logic_and(x[0] > 0, x[1] != x[2]), 1, 2),
                                          ca.if_else(ca.logic_or(x[0] > 0.5, x[2] < -0.5), x[0], x[2]))])
    rng = np.random.default_rng(1)
    args = [rng.normal(0, 1, (4000, 3)).astype(np.float32).astype(float)]
    _check_bound(f, args)


def _bound_of(expr, x, inputs):
    f = ca.Function("f", [x], [expr])
    _, bounds = roundoff.bounds(f, [np.array([inputs], dtype=float)], "float")
    return float(bounds[0][0, 0])


def test_bound_is_unbounded_where_the_float_result_can_be_anything():
    """A pole, a zero divisor or a branch cut within the operands' errors (found by review)."""
    x = ca.SX.sym("x", 3)
    near = [1.0, float(np.float32(0.1)), -1.0]             # 0.1 * x0 - x1: zero within its rounding
    assert _bound_of(ca.tan(x[0] * 0.273 + x[1] * 0.1), x, [5.3886871337890625, 0.996846616268158, 0]) == np.inf
    assert _bound_of((0.1 * x[0] - x[1]) ** x[2], x, near) == np.inf
    assert _bound_of(ca.fmod(x[2], 0.1 * x[0] - x[1]), x, near) == np.inf
    assert _bound_of(ca.atan2(0.1 * x[0] - x[1], x[2]), x, near) >= 2 * np.pi


@pytest.mark.parametrize("name", [p.stem for p in sorted((ROOT / "specs").glob("*.yaml"))])
def test_bound_holds_for_a_whole_design_in_float(name):
    """Every output of the design's step, evaluated in float32 operation by operation, lies within
    its bound (random states and inputs as verify draws them)."""
    text = (ROOT / "specs" / f"{name}.yaml").read_text()
    if "real: float" not in text:
        text = text.replace("sample_time:", "real: float\nsample_time:", 1)
    d = syncgen.design(syncgen.spec.loads(text))
    rng = np.random.default_rng(2)
    m, n = 500, d.spec.n
    # the law (<name>_step) and, with sensors, the count path (<name>_step_counts: y, dy in place of q, dq)
    for fun, nx in [(d.step, d.n_law_states)] + ([(d.step_counts, d.n_states)] if d.step_counts else []):
        args = [rng.normal(0, 10, (m, nx)), rng.integers(0, 2, (m, nx)).astype(float),
                (rng.random((m, n)) < 0.85).astype(float)] + [rng.normal(0, s, (m, n)) for s in (2.0, 5.0, 2.0, 5.0)]
        args = [a.astype(np.float32).astype(float) for a in args]
        values, _ = roundoff.bounds(fun, args, "float")
        want = [np.array(v) for v in fun.map(m)(*[a.T for a in args])]
        for v, w in zip(values, want):                     # the bound's own evaluation is the design's
            np.testing.assert_allclose(v, w.T, rtol=1e-12, atol=1e-12)
        _check_bound(fun, args)
        _, bounds = roundoff.bounds(fun, args, "float")
        assert np.mean(np.isfinite(np.hstack(bounds))) > 0.99     # and a bound, not a shrug


def _build(tmp_path, text, mutate=None):
    d = syncgen.design(syncgen.spec.loads(text))
    files = codegen.render(d)
    if mutate:
        c = f"{d.spec.name}.c"
        files[c] = mutate(files[c].decode()).encode()
    for fname, data in files.items():
        (tmp_path / fname).write_bytes(data)
    return d, tmp_path


def _one_literal_changed(old: str, new: str):
    def mutate(c: str) -> str:
        assert len(re.findall(re.escape(old) + r"(?![0-9.e])", c)) >= 1, old
        return re.sub(re.escape(old) + r"(?![0-9.e])", new, c, count=1)
    return mutate


# a spec with the DOB and the literal gains (paper4_coupled_error now reads encoder counts)
PAPER = (ROOT / "specs" / "paper4_sync.yaml").read_text()
PAPER_FLOAT = PAPER.replace("sample_time:", "real: float\nsample_time:", 1)
# encoder counts through the observer (<name>_step_counts): its equivalence checks must catch a wrong step too
COUNTS = (ROOT / "specs" / "paper4_coupled_error.yaml").read_text()
COUNTS_FLOAT = COUNTS.replace("sample_time:", "real: float\nsample_time:", 1)


@pytest.mark.parametrize("text, old, new", [
    (PAPER, "250.0", "250.00000001"),            # double: C off by 4e-11 relative
    (PAPER_FLOAT, "250.0f", "250.001f"),         # float: C off by 4e-6 relative (66 ulps)
    (PAPER_FLOAT, "6.5f", "6.50001f"),           # float: K off by 1.5e-6 relative (21 ulps)
    (COUNTS, "7.134794362258797e-05", "7.134794362258798e-05"),   # double: one count off by 1 ulp
    (COUNTS_FLOAT, "0.9830454f", "0.9830464f"),   # float: the observer gain M1 - 1 off by 1e-6 relative
], ids=["double_C", "float_C", "float_K", "double_count", "float_observer"])
def test_equivalence_fails_a_step_that_is_slightly_wrong(tmp_path, text, old, new):
    (tmp_path / "good").mkdir()
    (tmp_path / "bad").mkdir()
    _, good_dir = _build(tmp_path / "good", text)
    d, bad_dir = _build(tmp_path / "bad", text, _one_literal_changed(old, new))
    good = {c.name: c for c in verify._equivalence(d, good_dir)}
    bad = {c.name: c for c in verify._equivalence(d, bad_dir)}
    assert all(c.passed for c in good.values()), good
    assert not all(c.passed for c in bad.values()), bad


def test_float_press_with_cancelling_sync_states_passes(tmp_path):
    """Three axes on one platen (common-difference T, coupled control, sliding law, float): the sync
    observer's difference states stay ~1e-4 while their operands are ~1e4. The C is right; the
    relative tolerance verify used before failed it (0.014 and 0.026 against 1e-3)."""
    text = """\
syncgen: 1
name: press3
real: float
sample_time: 1.0e-4
axes:
  - {name: left, inertia: 0.02, torque_limit: 5}
  - {name: mid, inertia: 0.02, torque_limit: 5}
  - {name: right, inertia: 0.025, torque_limit: 5}
disturbance_observer: {gain: 800}
coupling: {mode: coupled_control, matrix: common_difference, lambda: 0.5}
control:
  C: 60
  law: {type: sliding, U: 40, boundary_layer: 0.5}
  observer_gain: 800
simulation:
  duration: 1
  reference: {type: sine, amplitude: 0.2, frequency: 0.5, offset: 0.1}
"""
    d, out = _build(tmp_path, text)
    checks = {c.name: c for c in verify._equivalence(d, out)}
    assert all(c.passed for c in checks.values()), checks
    assert 0 < checks["equivalence.trajectory"].value <= 1


def test_trajectory_starting_where_a_float_cannot_stand_passes(tmp_path):
    """A float build receives q(0) = 10.1 rounded to float: the check compares the design at what the C
    step received, not at the double start (review: it reported 9.1 x the bound for a correct step)."""
    text = (ROOT / "specs" / "paper4_finite_time.yaml").read_text()
    text = re.sub(r"reference: \{type: constant, value: [^}]*\}", "reference: {type: constant, value: 10.2}\n"
                  "  initial_position: 10.1", text)
    assert "initial_position: 10.1" in text and "real: float" in text
    d, out = _build(tmp_path, text)
    check = next(c for c in verify._equivalence(d, out) if c.name == "equivalence.trajectory")
    assert check.passed, check
