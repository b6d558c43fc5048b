"""structure.apply(M, v): the value of the dense product M @ v, in fewer operations where M has structure."""

import math
import re
import subprocess

import casadi as ca
import numpy as np
import pytest

import syncgen
from syncgen.synthesis import cemit, structure
from syncgen.spec import named_matrix
from syncgen.toolchain import find_cc

NS = (1, 2, 4, 8, 16, 64)
RNG = np.random.default_rng(20240607)


def hadamard(n):
    return np.array(named_matrix("hadamard", n), dtype=float)


def omega(alpha, n):
    H = hadamard(n)
    return np.eye(n) + np.diag(np.broadcast_to(alpha, (n,))) @ np.diag(np.sign(np.diag(H))) @ H


def fun(M, product=structure.apply):
    v = ca.SX.sym("v", M.shape[1])
    return ca.Function("f", [v], [product(M, v)])


def ops(M, product=structure.apply, real="double"):
    return cemit.emit(fun(M, product), ["v"], ["y"], real, real).operations


def dense(M, v):
    return ca.DM(M) @ v


def assert_same_value(M, trials=4):
    """apply(M, v) evaluates to M @ v up to rounding: |y - M x| <= 1e-12 (|M| |x|) componentwise."""
    f = fun(M)
    for _ in range(trials):
        x = RNG.standard_normal(M.shape[1]) * 10.0 ** RNG.uniform(-3, 3)
        y = np.array(f(x)).ravel()
        bound = 1e-12 * (np.abs(M) @ np.abs(x)) + 1e-300
        assert np.all(np.abs(y - M @ x) <= bound), (np.max(np.abs(y - M @ x) / bound))


def cases(n):
    """(label, matrix, expected plan kind for n >= 8) of every structure the design produces."""
    H = hadamard(n)
    a = np.linspace(1.0e-3, 3.0e-3, n)
    alpha = np.linspace(0.3, 0.9, n)
    out = [("H", H, "hadamard"), ("H/n", H / n, "hadamard"), ("lambda T^-1", 0.8 * np.linalg.inv(H), "hadamard"),
           ("-2.5 H", -2.5 * H, "hadamard"),
           ("Omega", omega(0.8, n), "hadamard"), ("Omega per-axis alpha", omega(alpha, n), "hadamard"),
           ("Omega A^-1", omega(0.8, n) @ np.diag(1 / a), "hadamard"),
           ("Omega A^-1 per-axis", omega(alpha, n) @ np.diag(1 / a), "hadamard"),
           ("A Omega^-1", np.diag(a) @ np.linalg.inv(omega(0.8, n)), "hadamard"),
           ("A Omega^-1 alpha < 0", np.diag(a) @ np.linalg.inv(omega(-0.3, n)), "hadamard"),
           ("A H^-1", np.diag(a) @ np.linalg.inv(H), "hadamard"),
           ("H A^-1", H @ np.diag(1 / a), "hadamard"),
           ("A Omega^-1 per-axis alpha", np.diag(a) @ np.linalg.inv(omega(alpha, n)), "general"),
           ("diagonal", np.diag(a), "diagonal"), ("identity", np.eye(n), "diagonal"),
           ("common difference", np.array(named_matrix("common_difference", n), dtype=float), "general"),
           ("dense random", RNG.standard_normal((n, n)), "general")]
    return out


@pytest.mark.parametrize("n", NS)
def test_every_structure_gives_the_dense_value(n):
    for label, M, _ in cases(n):
        assert_same_value(M), label


@pytest.mark.parametrize("n", (8, 16, 64))
def test_hadamard_family_is_detected_and_cheaper(n):
    for label, M, kind in cases(n):
        p = structure.plan(M)
        assert p.kind == kind, (label, p.kind)
        if kind == "hadamard":
            assert ops(M) < ops(M, dense) * (0.7 if n == 8 else 0.5), label


@pytest.mark.parametrize("n", NS)
def test_scaled_hadamard_is_the_fast_transform(n):
    """c H: n log2 n additions/subtractions and one scaling per output (none when c = 1)."""
    log2n = n.bit_length() - 1
    H = hadamard(n)
    assert ops(H) == n * log2n
    for c in (1.0 / n, 0.8 / n, -2.5):
        assert ops(c * H) <= n * log2n + n
        assert_same_value(c * H)
    assert ops(np.linalg.inv(H)) <= n * log2n + n


@pytest.mark.parametrize("n", (4, 8, 16, 64))
def test_omega_products_cost_about_n_log_n(n):
    log2n = n.bit_length() - 1
    a = np.linspace(1.0e-3, 3.0e-3, n)
    for alpha in (0.8, np.linspace(0.3, 0.9, n)):
        assert ops(omega(alpha, n)) <= n * log2n + 2 * n                        # u_i + alpha_i s_i w_i
        assert ops(omega(alpha, n) @ np.diag(1 / a)) <= n * log2n + 3 * n       # and u = v / a
    assert ops(np.diag(a) @ np.linalg.inv(omega(0.8, n))) <= (n * log2n + 7 * n if n >= 8 else n * (2 * n - 1))


@pytest.mark.parametrize("n", NS)
def test_omega_inverse_closed_form(n):
    """(I + alpha S H)^-1 = (I - alpha X + alpha^2 X^2 - alpha^3 X^3) / (1 - (-1)^m alpha^4 n^2), X = S H,
    m = log2 n: from H S H = n J (J the reversal), exact for every scalar alpha where Omega is regular."""
    H = hadamard(n)
    S = np.diag(np.sign(np.diag(H)))
    J = np.eye(n)[::-1]
    assert np.array_equal(H @ S @ H, n * J)
    for alpha in (0.8, 0.3, -0.3, 2.0, 1.0 / math.sqrt(n) + 0.05):
        Om = np.eye(n) + alpha * S @ H
        if np.linalg.cond(Om) > 1e8:
            continue
        np.testing.assert_allclose(structure.omega_inverse(alpha, n), np.linalg.inv(Om), rtol=0,
                                   atol=1e-13 * np.max(np.abs(np.linalg.inv(Om))))


@pytest.mark.parametrize("n", (4, 8, 16))
def test_per_axis_alpha_inverse_is_not_in_the_family_and_stays_dense(n):
    """With a per-axis alpha, (I + diag(alpha) S H)^-1 is not a polynomial in S H of the closed form: the
    product stays the dense one (still exact)."""
    alpha = np.linspace(0.3, 0.9, n)
    M = np.linalg.inv(omega(alpha, n))
    scalar = structure.omega_inverse(float(np.mean(alpha)), n)
    assert np.max(np.abs(M - scalar)) > 1e-3
    assert structure.plan(M).kind == "general"
    assert ops(M) == ops(M, dense)
    assert_same_value(M)


@pytest.mark.parametrize("n", (3, 5, 6, 7, 12))
def test_non_power_of_two_falls_back(n):
    cd = np.array(named_matrix("common_difference", n), dtype=float)
    alpha = 0.5
    Om = np.eye(n) + alpha * np.diag(np.sign(np.diag(cd))) @ cd
    for M in (cd, Om, np.linalg.inv(Om), RNG.standard_normal((n, n))):
        assert structure.plan(M).kind == "general"
        assert_same_value(M)


def test_plus_minus_one_entries_cost_additions_only():
    """The common-difference matrix: additions and subtractions, zeros skipped, no product."""
    for n in (3, 4, 7):
        cd = np.array(named_matrix("common_difference", n), dtype=float)
        k = cemit.emit(fun(cd), ["v"], ["y"], "double", "double")
        assert k.operations == int(np.count_nonzero(cd)) - n
        assert "*" not in k.body


def test_general_matrix_skips_zeros_and_shares_equal_magnitudes():
    M = np.array([[0.0, 2.0, -2.0, 0.0], [1.0, 0.0, 0.0, -1.0], [3.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    assert ops(M) == 2 + 1 + 1          # 2 (v1 - v2); v0 - v3; 3 v0; 0
    assert_same_value(M)
    assert structure.plan(np.zeros((3, 3))).kind == "zero"
    assert_same_value(np.array([[1.0, 2.0, 3.0]]))           # not square
    assert_same_value(np.array([[1.0], [-1.0], [0.5]]))


def test_near_structures_are_not_mistaken():
    """A Hadamard-like matrix off by 1e-9 in one entry is not evaluated as the structure."""
    for n in (8, 16):
        M = omega(0.8, n)
        M[3, 5] *= 1.0 + 1e-9
        assert structure.plan(M).kind == "general"
        assert_same_value(M)
        H = hadamard(n) / n
        H[0, 1] += 1e-9
        assert structure.plan(H).kind == "general"


def test_detection_does_not_trade_accuracy_for_operations():
    """n = 4: the four terms of a row are dependent, so some matrices fit only with heavy cancellation;
    those stay general (the rounding-error bound may not grow more than structure.AMPLIFICATION)."""
    M = np.diag(np.linspace(1e-3, 2e-3, 4)) @ np.linalg.inv(omega(np.linspace(0.3, 0.9, 4), 4))
    assert structure.plan(M).kind == "general"


def test_shape_mismatch_is_an_error():
    with pytest.raises(ValueError):
        structure.apply(np.eye(3), ca.SX.sym("v", 4))


def test_float_kernel_literals_are_float():
    n = 8
    a = np.linspace(1.0e-3, 3.0e-3, n)
    M = np.diag(a) @ np.linalg.inv(omega(0.8, n))
    body = cemit.emit(fun(M), ["v"], ["y"], "float", "float").body
    literals = re.findall(r"(?<![\w\[])(\d+\.\d*(?:e[-+]?\d+)?f?|\d+e[-+]?\d+f?)", body)
    assert literals and all(lit.endswith("f") for lit in literals), literals[:5]


SPEC = """
syncgen: 1
name: t
sample_time: 1.0e-4
axes: [{axes}]
disturbance_observer: {{gain: 1000}}
coupling: {coupling}
control: {{C: 30, law: {{type: linear, K: 5}}, observer_gain: 800}}
"""


def _spec(n, coupling, inertia=None):
    inertia = inertia or [1.0e-3] * n
    axes = ", ".join(f"{{name: a{i}, inertia: {inertia[i]}, torque_limit: 2}}" for i in range(n))
    return syncgen.loads_spec(SPEC.format(axes=axes, coupling=coupling))


@pytest.mark.parametrize("n", (4, 8, 16))
@pytest.mark.parametrize("coupling", ["{mode: coupled_error, matrix: hadamard, alpha: 0.8}",
                                      "{mode: coupled_control, matrix: hadamard, lambda: 0.8}",
                                      "{mode: sync, matrix: hadamard}"])
def test_design_step_is_unchanged_and_cheaper(n, coupling):
    """The whole step: the same values as with dense products, fewer operations in the emitted C."""
    inertia = list(np.linspace(1.0e-3, 2.0e-3, n))
    spec = _spec(n, coupling, inertia)
    d = syncgen.design(spec)
    with structure.dense():
        d0 = syncgen.design(spec)
    assert d.kernel.operations < d0.kernel.operations
    if n >= 8:
        assert d.kernel.operations < 0.8 * d0.kernel.operations
    rng = np.random.default_rng(n)
    nx = d.n_states
    for _ in range(3):
        args = [rng.uniform(-1, 1, nx) * 100, np.ones(nx), np.ones(n)] + [rng.uniform(-1e-2, 1e-2, n) for _ in range(4)]
        for a_, b_ in zip(d.step(*args), d0.step(*args)):
            a_, b_ = np.array(a_).ravel(), np.array(b_).ravel()
            assert np.max(np.abs(a_ - b_)) <= 1e-12 * max(1.0, np.max(np.abs(b_)))


@pytest.mark.parametrize("real", ["double", "float"])
def test_fmin_fmax_against_a_constant_are_the_library_functions(real, tmp_path):
    """cemit writes fmax(x, c) as (x > c) ? x : c for a non-zero constant c: the same result for every x,
    NaN, infinities and signed zeros included (compiled and compared bit for bit with the library's)."""
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [ca.vertcat(ca.fmax(x, -2.0), ca.fmin(x, 2.0), ca.fmin(ca.fmax(x / 0.5, -1.0), 1.0))])
    k = cemit.emit(f, ["x"], ["y"], real, real)
    assert "fmax" not in k.body and "fmin" not in k.body
    sfx, lit = ("f", "f") if real == "float" else ("", "")
    src = tmp_path / "t.c"
    src.write_text(f"""#include <math.h>
#include <stdio.h>
#include <string.h>
static void law(const {real} x[1], {real} y[3])
{{
{k.body}
}}
int main(void)
{{
    const {real} xs[] = {{NAN, -NAN, INFINITY, -INFINITY, 0.0{lit}, -0.0{lit}, -2.0{lit}, 2.0{lit}, 1.5{lit}, -7.0{lit},
                         3.0{lit}, 0.5{lit}, -0.5{lit}, 1e30{lit}}};
    int i, bad = 0;
    for (i = 0; i < (int)(sizeof xs / sizeof xs[0]); i++) {{
        {real} y[3], r[3];
        volatile {real} v = xs[i];
        law(xs + i, y);
        r[0] = fmax{sfx}(v, -2.0{lit}); r[1] = fmin{sfx}(v, 2.0{lit}); r[2] = fmin{sfx}(fmax{sfx}(v / 0.5{lit}, -1.0{lit}), 1.0{lit});
        if (memcmp(y, r, sizeof y) != 0) {{ printf("%g\\n", (double)xs[i]); bad++; }}
    }}
    return bad;
}}
""")
    exe = tmp_path / "t"
    subprocess.run(find_cc().split() + ["-std=c99", "-O2", "-ffp-contract=off", str(src), "-o", str(exe), "-lm"],
                   check=True)
    r = subprocess.run([str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout
