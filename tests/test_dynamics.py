"""Rigid-body dynamics of the validation plant (simulation.plant.dynamics): C(q, dq) dq and g(q) derived
by AD against the hand-derived 2-link arm, energy conservation of the unforced frictionless system (in
Python on the CasADi function, and in the emitted C with its Cholesky solve), the symmetric and positive
definite checks over the domain, and the spec reader's located errors."""

import re
import subprocess
from importlib import resources

import casadi as ca
import jinja2
import numpy as np
import pytest

import syncgen
from syncgen.errors import SpecError
from syncgen.spec.dynamics import Dynamics, check_plant_keys, read_dynamics
from syncgen.spec.reader import Ctx
from syncgen.spec.yamlload import load_yaml
from syncgen.synthesis import dynamics as D
from syncgen.toolchain import STRICT, compile_c

from conftest import ROOT

# the 2-link arm in a vertical plane: q1 from the horizontal, centres of mass at mid-link, rods
ARM = dict(m1=2.0, m2=1.5, l1=0.3, lc1=0.15, lc2=0.125, I1=2.0 * 0.3 ** 2 / 12, I2=1.5 * 0.25 ** 2 / 12, g=9.81)
ARM_M = (("I1 + I2 + m1*lc1^2 + m2*(l1^2 + lc2^2 + 2*l1*lc2*cos(q2))", "I2 + m2*(lc2^2 + l1*lc2*cos(q2))"),
         ("I2 + m2*(lc2^2 + l1*lc2*cos(q2))", "I2 + m2*lc2^2"))
ARM_V = "(m1*lc1 + m2*l1)*g*sin(q1) + m2*lc2*g*sin(q1 + q2)"
ARM_DOMAIN = [(-1.5, 1.5), (0.2, 2.8)]

# a 3-axis system with every entry of M depending on other coordinates (no physical meaning, but a
# Lagrangian one: symmetric, positive definite on |q| <= 1 by Gershgorin), to catch index slips in C
GEN_M = (("2.5 + cos(q2) + 0.3*sin(q3)", "0.4*cos(q1 - q3)", "0.2*sin(q2)*cos(q1)"),
         ("0.4*cos(q1 - q3)", "1.5 + 0.5*sin(q1)*cos(q3)", "0.1*q2"),
         ("0.2*sin(q2)*cos(q1)", "0.1*q2", "1.2 + 0.3*cos(q1 + q2)"))
GEN_V = "0.5*(q1^2 + 2*q2^2 + q3^2) + sin(q1*q3)"
GEN_DOMAIN = [(-1.0, 1.0)] * 3


def _model(M, V, constants=(), names=("q1", "q2")):
    return D.build(Dynamics(tuple(tuple(r) for r in M), V, tuple(constants)), list(names))


@pytest.fixture(scope="module")
def arm():
    return _model(ARM_M, ARM_V, ARM.items())


def _hand_arm(q, w):
    c = ARM
    c2 = np.cos(q[1])
    h = c["m2"] * c["l1"] * c["lc2"]
    M = np.array([[c["I1"] + c["I2"] + c["m1"] * c["lc1"] ** 2 + c["m2"] * (c["l1"] ** 2 + c["lc2"] ** 2) + 2 * h * c2,
                   c["I2"] + c["m2"] * c["lc2"] ** 2 + h * c2],
                  [c["I2"] + c["m2"] * c["lc2"] ** 2 + h * c2, c["I2"] + c["m2"] * c["lc2"] ** 2]])
    s2 = np.sin(q[1])
    Cdq = np.array([-h * s2 * (2 * w[0] * w[1] + w[1] ** 2), h * s2 * w[0] ** 2])
    g2 = c["m2"] * c["lc2"] * c["g"] * np.cos(q[0] + q[1])
    g = np.array([(c["m1"] * c["lc1"] + c["m2"] * c["l1"]) * c["g"] * np.cos(q[0]) + g2, g2])
    return M, Cdq, g


def test_two_link_arm_matches_the_hand_derivation(arm):
    rng = np.random.default_rng(1)
    for _ in range(200):
        q, w = rng.uniform(-3, 3, 2), rng.normal(0, 4, 2)
        M, Cdq, g = (np.array(v).ravel() for v in arm.function(q, w))
        hM, hC, hg = _hand_arm(q, w)
        assert np.allclose(M, hM.ravel(), rtol=0, atol=1e-13)
        assert np.allclose(Cdq, hC, rtol=1e-12, atol=1e-13)
        assert np.allclose(g, hg, rtol=1e-12, atol=1e-13)


def _rk4_energy_drift(fun, energy, q, w, dt, steps):
    """RK4 of M q'' + C w + g = 0 with `fun` (q, w) -> (M, Cw, g): the largest |E - E0| / E0's scale."""
    def acc(q, w):
        M, c, g = (np.array(v) for v in fun(q, w))
        return np.linalg.solve(M, -(c + g).ravel())

    def total(q, w):
        t, v = energy(q, w)
        return float(t) + float(v), float(t)
    e0, t0 = total(q, w)
    drift = 0.0
    for _ in range(steps):
        k1q, k1w = w, acc(q, w)
        k2q, k2w = w + 0.5 * dt * k1w, acc(q + 0.5 * dt * k1q, w + 0.5 * dt * k1w)
        k3q, k3w = w + 0.5 * dt * k2w, acc(q + 0.5 * dt * k2q, w + 0.5 * dt * k2w)
        k4q, k4w = w + dt * k3w, acc(q + dt * k3q, w + dt * k3w)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        w = w + dt / 6 * (k1w + 2 * k2w + 2 * k3w + k4w)
        drift = max(drift, abs(total(q, w)[0] - e0))
    return drift / t0


@pytest.mark.parametrize("case", ["arm", "general"])
def test_unforced_frictionless_system_conserves_energy(case, arm):
    model = arm if case == "arm" else _model(GEN_M, GEN_V, names=("q1", "q2", "q3"))
    n = model.q.shape[0]
    q0, w0 = np.array([0.3, 1.0, -0.2][:n]), np.array([2.0, -3.0, 1.5][:n])
    # the drift is RK4's truncation error only: small, and falling as dt^4 (16x when dt halves)
    coarse = _rk4_energy_drift(model.function, model.energy, q0, w0, 2e-3, 750)
    drift = _rk4_energy_drift(model.function, model.energy, q0, w0, 1e-3, 1500)
    assert drift < 1e-6 and coarse / drift > 12, f"energy drift {coarse:.3g}, then {drift:.3g} at half the step"
    # the property has teeth: without the -1/2 d/dq (w^T M w) term of the Christoffel symbols it fails
    wrong = ca.Function("wrong", [model.q, model.w], [model.M, ca.mtimes(ca.jacobian(ca.mtimes(model.M, model.w),
                                                                              model.q), model.w), model.g])
    assert _rk4_energy_drift(wrong, model.energy, q0, w0, 1e-3, 1500) > 1e-3


# ------------------------------------------------------------------------------------------- the C

DRIVER = """#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#define N {n}
{include}
/* no argument: read q w f triples from stdin, print M, bias, status, acc.
 * "rk4 STEPS DT": read q w, integrate the unforced system, print q w after each step */
int main(int argc, char **argv)
{{
    double q[N], w[N], f[N] = {{0.0}}, M[N * N], bias[N], acc[N];
    int k;
    if (argc == 4) {{
        long steps = atol(argv[2]), s;
        double dt = atof(argv[3]);
        for (k = 0; k < N; k++) {{ if (scanf("%lf", &q[k]) != 1) return 2; }}
        for (k = 0; k < N; k++) {{ if (scanf("%lf", &w[k]) != 1) return 2; }}
        for (s = 0; s < steps; s++) {{
            double k1[N], k2[N], k3[N], k4[N], tq[N], tw[N];
            dynamics_accel(q, w, f, k1);
            for (k = 0; k < N; k++) {{ tq[k] = q[k] + 0.5 * dt * w[k]; tw[k] = w[k] + 0.5 * dt * k1[k]; }}
            dynamics_accel(tq, tw, f, k2);
            for (k = 0; k < N; k++) {{
                tq[k] = q[k] + 0.5 * dt * (w[k] + 0.5 * dt * k1[k]);
                tw[k] = w[k] + 0.5 * dt * k2[k];
            }}
            dynamics_accel(tq, tw, f, k3);
            for (k = 0; k < N; k++) {{ tq[k] = q[k] + dt * (w[k] + 0.5 * dt * k2[k]); tw[k] = w[k] + dt * k3[k]; }}
            dynamics_accel(tq, tw, f, k4);
            for (k = 0; k < N; k++) {{
                q[k] += dt * w[k] + dt * dt / 6.0 * (k1[k] + k2[k] + k3[k]);
                w[k] += dt / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]);
                printf("%.17g %.17g ", q[k], w[k]);
            }}
            printf("\\n");
        }}
        return 0;
    }}
    for (;;) {{
        int status;
        for (k = 0; k < N; k++) {{ if (scanf("%lf", &q[k]) != 1) return 0; }}
        for (k = 0; k < N; k++) {{ if (scanf("%lf", &w[k]) != 1) return 2; }}
        for (k = 0; k < N; k++) {{ if (scanf("%lf", &f[k]) != 1) return 2; }}
        dynamics(q, w, M, bias);
        status = dynamics_accel(q, w, f, acc);
        for (k = 0; k < N * N; k++) printf("%.17g ", M[k]);
        for (k = 0; k < N; k++) printf("%.17g ", bias[k]);
        printf("%d ", status);
        for (k = 0; k < N; k++) printf("%.17g ", acc[k]);
        printf("\\n");
    }}
}}
"""


def render_include(dd: D.DynamicsDesign) -> str:
    """templates/sim_dynamics.c.j2 rendered as codegen's environment would (sim.c.j2 includes it)."""
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(resources.files("syncgen.templates"))),
                             undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True, autoescape=False)
    return env.get_template("sim_dynamics.c.j2").render(D.sim_context(dd))


def _driver(dd, n, tmp_path, name, cc="gcc", opt="-O2"):
    src = tmp_path / f"{name}.c"
    src.write_text(DRIVER.format(n=n, include=render_include(dd)))
    exe = tmp_path / name
    compile_c([src], exe, cc=cc, flags=STRICT + (opt, "-Wshadow", "-Wdouble-promotion", "-Wconversion"))
    return exe


def _designs():
    arm = D.design(Dynamics(ARM_M, ARM_V, tuple(ARM.items())), ["q1", "q2"], ARM_DOMAIN)
    gen = D.design(Dynamics(GEN_M, GEN_V, ()), ["q1", "q2", "q3"], GEN_DOMAIN)
    return {"arm": (arm, 2), "general": (gen, 3)}


@pytest.fixture(scope="module")
def designs():
    return _designs()


@pytest.mark.parametrize("case", ["arm", "general"])
def test_emitted_c_compiles_without_warnings(case, designs, compiler, tmp_path):
    dd, n = designs[case]
    for opt in ("-O0", "-O2"):
        _driver(dd, n, tmp_path, f"{case}{opt}", cc=compiler, opt=opt)


@pytest.mark.parametrize("case", ["arm", "general"])
def test_emitted_c_matches_the_casadi_function(case, designs, tmp_path):
    dd, n = designs[case]
    exe = _driver(dd, n, tmp_path, case)
    rng = np.random.default_rng(7)
    rows = [np.concatenate([rng.uniform(-1, 1, n) + (np.array([0, 1.5, 0][:n]) if case == "arm" else 0),
                            rng.normal(0, 3, n), rng.normal(0, 5, n)]) for _ in range(300)]
    out = subprocess.run([str(exe)], input="\n".join(" ".join(repr(float(v)) for v in r) for r in rows),
                         capture_output=True, text=True, check=True).stdout.split("\n")
    for r, line in zip(rows, out):
        vals = np.array(line.split(), dtype=float)
        q, w, f = r[:n], r[n:2 * n], r[2 * n:]
        M, Cdq, g = (np.array(v) for v in dd.model.function(q, w))
        assert np.allclose(vals[:n * n], M.ravel(), rtol=1e-13, atol=1e-15)
        bias = (Cdq + g).ravel()
        assert np.allclose(vals[n * n:n * n + n], bias, rtol=1e-12, atol=1e-12 * np.max(np.abs(bias)))
        assert vals[n * n + n] == 0
        acc = np.linalg.solve(M, f - bias)
        assert np.allclose(vals[n * n + n + 1:], acc, rtol=1e-11, atol=1e-12 * np.max(np.abs(acc)))


@pytest.mark.parametrize("case", ["arm", "general"])
def test_emitted_c_conserves_energy(case, designs, tmp_path, figure):
    dd, n = designs[case]
    exe = _driver(dd, n, tmp_path, case)
    q0, w0 = np.array([0.3, 1.0, -0.2][:n]), np.array([2.0, -3.0, 1.5][:n])
    steps, dt = 20000, 1e-4
    text = subprocess.run([str(exe), "rk4", str(steps), repr(dt)], input=" ".join(repr(float(v)) for v in [*q0, *w0]),
                          capture_output=True, text=True, check=True).stdout
    states = np.array(text.split(), dtype=float).reshape(steps, n, 2)
    energy = dd.model.energy.map(steps)
    t, v = (np.array(x).ravel() for x in energy(states[:, :, 0].T, states[:, :, 1].T))
    t0, v0 = (float(x) for x in dd.model.energy(q0, w0))
    drift = np.max(np.abs(t + v - (t0 + v0))) / t0
    figure(f"dynamics {case}: C RK4 at dt = {dt:g}, {steps} steps: energy drift {drift:.2g} of the kinetic energy; "
           f"kinetic energy varied {np.min(t):.3g} to {np.max(t):.3g} J")
    assert np.ptp(t) > 0.1 * t0          # energy really moved between kinetic and potential
    assert drift < 1e-9


def test_not_positive_definite_is_refused_at_a_point():
    model = _model([["1", "0"], ["0", "cos(q2)"]], "0")
    with pytest.raises(SpecError) as err:
        D.check(model, ["q1", "q2"], [(-1.0, 1.0), (0.0, 2.9)], line_of=lambda p: 42, source="arm.yaml")
    e = err.value
    assert e.path == "simulation.plant.dynamics.mass_matrix" and e.line == 42
    m = re.search(r"not positive definite at q1 = (\S+), q2 = (\S+) \(smallest eigenvalue (\S+)\)", e.message)
    assert m, e.message
    q2, eig = float(m.group(2).rstrip(",")), float(m.group(3))
    assert np.pi / 2 < q2 <= 2.9 and eig == pytest.approx(np.cos(q2), rel=1e-3) and eig < 0


def test_a_singular_point_between_grid_points_is_found():
    model = _model([["1", "0"], ["0", "(q2 - 0.70710678)^2"]], "0")
    with pytest.raises(SpecError) as err:
        D.check(model, ["q1", "q2"], [(-1.0, 1.0), (0.0, 2.0)])
    assert "found between grid points" in err.value.message
    q2 = float(re.search(r"q2 = ([-0-9.e]+)", err.value.message).group(1))
    assert abs(q2 - 0.70710678) < 1e-5


def test_asymmetric_mass_matrix_is_refused():
    model = _model([["1", "0.1*cos(q1)"], ["0.1", "1"]], "0")
    with pytest.raises(SpecError) as err:
        D.check(model, ["q1", "q2"], [(-1.0, 1.0), (0.0, 1.0)])
    assert err.value.path == "simulation.plant.dynamics.mass_matrix[0][1]"
    assert "not symmetric" in err.value.message
    # equal up to rounding (the same entry written two ways) is symmetric
    ok = _model([["2", "0.1*cos(q1 + q2)"], ["cos(q2 + q1)/10", "1"]], "0")
    assert D.check(ok, ["q1", "q2"], [(-1.0, 1.0), (0.0, 1.0)]).symmetry.startswith("numeric")


def test_non_finite_mass_matrix_or_gravity_is_refused():
    with pytest.raises(SpecError, match="M\\(q\\) is not finite at q1 = 0"):
        D.check(_model([["1 + 1/q1", "0"], ["0", "1"]], "0"), ["q1", "q2"], [(-1.0, 1.0), (0.0, 1.0)])
    with pytest.raises(SpecError) as err:
        D.check(_model([["1", "0"], ["0", "1"]], "sqrt(q2)"), ["q1", "q2"], [(-1.0, 1.0), (0.0, 1.0)])
    assert err.value.path == "simulation.plant.dynamics.potential" and "g(q) = dV/dq is not finite" in err.value.message


def test_arm_check_figures(figure):
    dd = _designs()["arm"][0]
    assert dd.check.symmetry == "symbolic"
    figure(f"dynamics arm2: M positive definite over the domain, smallest eigenvalue {dd.check.eig_min:.4g} at "
           f"{dd.check.eig_min_at}, largest condition number {dd.check.cond_max:.3g}, {dd.check.grid_points} points; "
           f"C kernel {dd.kernel.operations} operations, {dd.kernel.calls} calls")
    assert dd.check.eig_min > 0


# ------------------------------------------------------------------------------------ the spec reader

DYN_YAML = """\
  plant:
    viscous: 1.0e-3
    coulomb: 0.005
    load: [0.02, -0.01]
    dynamics:
      constants: {m1: 2.0, m2: 1.5, lc1: 0.15, lc2: 0.125, I1: 0.015, I2: 0.0078125, g: 9.81}
      mass_matrix:
        - ["I1 + I2 + m1*lc1^2 + m2*(l1^2 + lc2^2 + 2*l1*lc2*cos(q2))", "I2 + m2*(lc2^2 + l1*lc2*cos(q2))"]
        - ["I2 + m2*(lc2^2 + l1*lc2*cos(q2))", "I2 + m2*lc2^2"]
      potential: "(m1*lc1 + m2*l1)*g*sin(q1) + m2*lc2*g*sin(q1 + q2)"
"""


@pytest.fixture(scope="module")
def arm_spec():
    return syncgen.load_spec(ROOT / "specs" / "arm2_circle.yaml")


def _read(arm_spec, edit=lambda text: text, task="spec"):
    """read_dynamics on arm2_circle.yaml with DYN_YAML (edited) as its plant: the YAML gives the lines."""
    text = (ROOT / "specs" / "arm2_circle.yaml").read_text()
    text, count = re.subn(r"^  plant:.*?(?=^  \S)", lambda _: edit(DYN_YAML), text, count=1, flags=re.M | re.S)
    assert count == 1
    tree, lines = load_yaml(text.encode(), "arm.yaml")
    ctx = Ctx(lines, "arm.yaml")
    plant = tree["simulation"]["plant"]
    dyn = read_dynamics(ctx, plant["dynamics"], arm_spec.axes, arm_spec.task if task == "spec" else task)
    return dyn, ctx, plant, lines


def test_reader_merges_the_constants_and_the_model_matches_the_arm(arm_spec, arm):
    dyn, _, _, lines = _read(arm_spec)
    names = [k for k, _ in dyn.constants]
    assert names[:7] == ["m1", "m2", "lc1", "lc2", "I1", "I2", "g"] and {"l1", "l2"} <= set(names)
    model = D.build(dyn, ["q1", "q2"], lambda p: lines.get(p), "arm.yaml")
    q, w = np.array([0.4, 1.2]), np.array([1.0, -2.0])
    for a, b in zip(model.function(q, w), arm.function(q, w)):
        assert np.allclose(np.array(a), np.array(b), rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("old, new, path, message", [
    ('        - ["I2 + m2*(lc2^2 + l1*lc2*cos(q2))", "I2 + m2*lc2^2"]\n', "", "mass_matrix",
     "must be 2 rows of 2 expressions (M(q) is n x n, n = 2 axes), got 1 rows"),
    ('"I2 + m2*lc2^2"]', '"I2 + m2*lc2^2", "0"]', "mass_matrix[1]", "must be a row of 2 expressions, got 3 entries"),
    ('"I2 + m2*lc2^2"]', "true]", "mass_matrix[1][1]", "must be an expression string or a number, got a boolean"),
    ("I2: 0.0078125,", "I2: 0.0078125, l1: 0.3,", "constants.l1", "'l1' is already task.constants.l1 (= 0.3)"),
    ("I2: 0.0078125,", "I2: 0.0078125, q2: 1,", "constants.q2", "'q2' is already an axis name"),
    ("I2: 0.0078125,", "I2: 0.0078125, cos: 1,", "constants.cos", "'cos' is already a function"),
    ("I2: 0.0078125,", "I2: 1.0e13,", "constants.I2", "magnitude must lie within"),
    ("      potential:", "      potental:", "potental", "unknown key 'potental'; did you mean 'potential'?"),
    ("      mass_matrix:\n", "      mass_matrix:\n      inertia_scale: 2\n", "inertia_scale", "unknown key"),
    ('potential: "(m1', 'potential: "' + "q1 + " * 400 + '(m1', "potential", "must be at most 2000 characters"),
])
def test_reader_errors_name_the_key_and_line(arm_spec, old, new, path, message):
    assert old in DYN_YAML
    with pytest.raises(SpecError) as err:
        _read(arm_spec, lambda text: text.replace(old, new))
    e = err.value
    assert e.path == f"simulation.plant.dynamics.{path}", str(e)
    assert message in e.message, str(e)
    assert e.line is not None and e.source == "arm.yaml"


def test_reader_requires_the_task_modes_and_a_bounded_domain(arm_spec):
    with pytest.raises(SpecError, match="applies only to the task modes") as err:
        _read(arm_spec, task=None)
    assert err.value.path == "simulation.plant.dynamics"
    unbounded = type(arm_spec.task)(None, ((1.0, 0.0), (0.0, 1.0)), (), ((-1.0, 1.0), (-np.inf, np.inf)))
    with pytest.raises(SpecError, match="is required with simulation.plant.dynamics") as err:
        _read(arm_spec, task=unbounded)
    assert err.value.path == "task.domain.q2"


def test_inertia_scale_is_refused_with_dynamics(arm_spec):
    dyn, ctx, plant, _ = _read(arm_spec)
    check_plant_keys(ctx, plant, None, dyn)                       # the spec as proposed: fine
    check_plant_keys(ctx, {"inertia_scale": [1.2, 0.8]}, None, None)   # without dynamics: its business
    with pytest.raises(SpecError, match="has no meaning with simulation.plant.dynamics") as err:
        check_plant_keys(ctx, {**plant, "inertia_scale": [1.2, 0.8]}, None, dyn)
    assert err.value.path == "simulation.plant.inertia_scale"
    with pytest.raises(SpecError) as err:
        check_plant_keys(ctx, plant, {"inertia_scale": [0.8, 1.2]}, dyn)
    assert err.value.path == "simulation.uncertainty.inertia_scale"


def test_expression_errors_are_located_at_the_entry(arm_spec):
    dyn, _, _, lines = _read(arm_spec, lambda t: t.replace('"I2 + m2*lc2^2"]', '"I2 + m2*lc2^2 + cos(q3)"]'))
    with pytest.raises(SpecError) as err:
        D.build(dyn, ["q1", "q2"], lambda p: lines.get(p), "arm.yaml")
    e = err.value
    assert e.path == "simulation.plant.dynamics.mass_matrix[1][1]" and "unknown name 'q3' at column 21" in e.message
    assert e.line == lines["simulation.plant.dynamics.mass_matrix[1][1]"]


def test_linearization_is_the_mass_matrix_and_the_gravity_stiffness(arm):
    q0 = np.array([0.2, 1.4])
    M0, K0 = D.linearization(arm, q0)
    assert np.allclose(M0, _hand_arm(q0, np.zeros(2))[0], atol=1e-14)
    eps = 1e-6
    gravity = lambda q: _hand_arm(q, np.zeros(2))[2]                # noqa: E731
    fd = np.column_stack([(gravity(q0 + eps * e) - gravity(q0 - eps * e)) / (2 * eps) for e in np.eye(2)])
    assert np.allclose(K0, fd, atol=1e-7) and np.allclose(K0, K0.T, atol=1e-13)
    assert D.sim_context(None) == {"dynamics": False}


def test_emitted_c_reports_a_mass_matrix_that_is_not_positive_definite(tmp_path):
    dd = D.design(Dynamics((("1", "0"), ("0", "cos(q2)")), "0", ()), ["q1", "q2"], [(-1.0, 1.0), (0.0, 1.0)])
    exe = _driver(dd, 2, tmp_path, "notpd")
    out = subprocess.run([str(exe)], input="0 3 0 0 1 1\n0 0.5 0 0 1 1\n", capture_output=True, text=True,
                         check=True).stdout.split("\n")
    bad, good = (np.array(line.split(), dtype=float) for line in out[:2])
    assert bad[6] == 1 and np.all(np.isnan(bad[7:]))            # outside the checked domain: status 1, NaN
    assert good[6] == 0 and np.allclose(good[7:], [1.0, 1.0 / np.cos(0.5)], rtol=1e-15)


def test_numbers_are_entries_too_and_a_design_variant_checks_the_centre_only(arm_spec):
    dyn, _, _, _ = _read(arm_spec, lambda t: t.replace('"I2 + m2*lc2^2"]', "0.03125]"))
    assert dyn.mass_matrix[1][1] == "0.03125"
    model = D.build(dyn, ["q1", "q2"])
    assert float(model.function([0.1, 1.0], [0.0, 0.0])[0][1, 1]) == 0.03125
    variant = D.check(model, ["q1", "q2"], ARM_DOMAIN, grid=False)
    assert variant.grid_points == 1 and variant.eig_min_at == (0.0, 1.5)


def test_the_arm_tracks_with_its_compensation_and_not_without():
    """arm2_circle on its rigid-body dynamics (links of 2 and 1.5 kg, gravity on): verify passes with the
    circle within acceptance.steady_state_error_max (1e-4 m); without any disturbance estimate it misses it
    by far (gravity pulls the arm off the circle), and without the DOB alone it is worse than with it."""
    from syncgen.check.verify import verify
    spec = syncgen.load_spec(ROOT / "specs" / "arm2_circle.yaml")
    report = verify(spec)
    assert report.passed, report.text()
    checks = {c.name: c for c in report.checks}
    ours = max(checks[f"acceptance.steady_state_error.{a.name}"].value for a in spec.axes)
    limit = spec.acceptance.steady_state_error_max
    assert ours <= limit
    assert checks["dynamics.without_compensation"].value > 10 * limit
    assert checks["dynamics.without_dob"].value > 2 * ours
    gravity = [float(c.detail.split("gravity g(q) up to ")[1].split()[0]) for name, c in checks.items()
               if name.startswith("dynamics.rejected.")]
    assert max(gravity) > 1.0          # N m: the load the compensation carries is gravity's, a real one


def test_the_certificate_analyses_the_arms_linearized_dynamics():
    """margins.plants gives the arm's rigid-body plant linearized at the operating point: one sample of it from
    rest, under a small torque on top of the gravity-holding one, is the nonlinear arm's step (RK4, 200
    substeps) to second order; and verify's certificate and margins are computed on it."""
    from syncgen.check import margins
    from syncgen.synthesis.taskspace import operating_point
    spec = syncgen.load_spec(ROOT / "specs" / "arm2_circle.yaml")
    plant = dict(margins.plants(spec))["rigid_body"]
    model = D.build(spec.simulation.plant.dynamics, [ax.name for ax in spec.axes])
    q0, n, ts = operating_point(spec), spec.n, spec.sample_time
    _, _, g0 = (np.array(v).ravel() for v in model.function(q0, np.zeros(n)))

    def acc(q, w, tau):
        M, cdq, g = (np.array(v) for v in model.function(q, w))
        return np.linalg.solve(M, tau - cdq.ravel() - g.ravel())

    # from rest: a small torque on top of the gravity-holding one, and a small displacement (gravity's stiffness)
    for dq0, dtau in ((np.zeros(n), np.array([1e-3, 0.0])), (np.zeros(n), np.array([0.0, -1e-3])),
                      (np.array([1e-4, -2e-4]), np.zeros(n))):
        q, w, h = q0 + dq0, np.zeros(n), ts / 200
        for _ in range(200):
            k1q, k1w = w, acc(q, w, g0 + dtau)
            k2q, k2w = w + h / 2 * k1w, acc(q + h / 2 * k1q, w + h / 2 * k1w, g0 + dtau)
            k3q, k3w = w + h / 2 * k2w, acc(q + h / 2 * k2q, w + h / 2 * k2w, g0 + dtau)
            k4q, k4w = w + h * k3w, acc(q + h * k3q, w + h * k3w, g0 + dtau)
            q, w = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q), w + h / 6 * (k1w + 2 * k2w + 2 * k3w + k4w)
        z0 = np.concatenate([dq0, np.zeros(n)])
        predicted = plant.A @ z0 + plant.B @ dtau
        moved = np.concatenate([q - q0, w]) - z0
        np.testing.assert_allclose(moved, predicted - z0, rtol=1e-3, atol=1e-6 * np.max(np.abs(predicted - z0)))
    K0 = np.array(ca.Function("K", [model.q], [ca.jacobian(model.g, model.q)])(q0))
    assert np.max(np.abs(K0)) > 1.0        # N m/rad: gravity's stiffness is in it, not only M(q0)
    np.testing.assert_allclose(plant.A_continuous[n:, :n], -np.linalg.solve(np.array(model.function(q0, np.zeros(n))[0]), K0))
