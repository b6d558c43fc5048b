"""The step for many axes as loops (staged.py, rolled.py, loops.py): from staged.ROLL_FROM axes the
configuration modes are written as one loop body per segment over constant tables. The loops must
compute exactly the design's step (double: bit for bit, on random states), the same law as the
straight-line construction (to rounding), keep their statement count as n grows, and give way to
straight-line code where the axes' arithmetic differs."""

import re
import subprocess

import numpy as np
import pytest

import syncgen
from syncgen.check import equivalence
from syncgen.emit import codegen
from syncgen.synthesis import staged
from syncgen.toolchain import ccontroller

from conftest import ROOT
from embedded import harness

MODES = {
    "tracking": "coupling: {mode: tracking}",
    "sync": "coupling: {mode: sync, matrix: hadamard}",
    "coupled_error": "coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}",
    "coupled_control": "coupling: {mode: coupled_control, matrix: hadamard, lambda: 0.8}",
    "coupled_error_difference": "coupling: {mode: coupled_error, matrix: common_difference, alpha: 0.5}",
    "coupled_control_difference": "coupling: {mode: coupled_control, matrix: common_difference, lambda: 0.8}",
    "coupled_control_paper": "coupling: {mode: coupled_control, matrix: hadamard, lambda: 0.5, formulation: paper}",
}
LAWS = {
    "linear": "{type: linear, K: 6.5}",
    "sliding": "{type: sliding, U: 2000, boundary_layer: 50}",
    "finite_time": "{type: finite_time, K: 200, rho: 0.5, boundary_layer: 1.0}",
    "implicit": "{type: sliding, U: 2000, discretization: implicit}",
}


def spec_text(n: int, coupling: str, law: str = LAWS["linear"], real: str = "double", extra: str = "",
              C=None, limits=None) -> str:
    inertia = [1.0e-3 * (1 + 0.1 * (k % 3)) for k in range(n)]
    limits = limits or [2.0] * n
    axes = "\n".join(f"  - {{name: a{k}, inertia: {inertia[k]!r}"
                     + (f", torque_limit: {limits[k]}" if limits[k] is not None else "") + "}" for k in range(n))
    C = C if C is not None else 250
    return f"""syncgen: 1
name: many
sample_time: 28.5e-6
real: {real}
axes:
{axes}
disturbance_observer: {{gain: 2500}}
{coupling}
control:
  C: {C}
  law: {law}
  observer_gain: 2500
{extra}
"""


def _design(text: str):
    return syncgen.design(syncgen.loads_spec(text, source="many.yaml"))


def _rolled(d) -> bool:
    return "for (k = 0; k <" in d.kernel.body


def _compiled(d, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    for name, data in codegen.render(d).items():
        (out / name).write_bytes(data)
    return ccontroller.load(out)


def _states(d, rng, count=30):
    n, nx = d.spec.n, d.n_states
    for _ in range(count):
        x = rng.normal(size=nx) * rng.choice([1e-3, 1.0, 1e2])
        started = (rng.random(nx) < 0.7).astype(float)
        en = (rng.random(n) < 0.9).astype(float)
        q, dq, ref, dref = (rng.normal(size=n) * s for s in (1e-3, 0.5, 1e-3, 0.5))
        yield x, started, en, q, dq, ref, dref


def _assert_c_is_the_step(d, tmp_path):
    """The compiled step and d.step (CasADi), bit for bit in double, on random states and inputs."""
    ctl = _compiled(d, tmp_path)
    for x, started, en, q, dq, ref, dref in _states(d, np.random.default_rng(3)):
        ctl.init()
        ctl.set_state(x, started, en)
        status, tau = ctl.step(q, dq, ref, dref)
        assert status == 0
        ref_tau, ref_x = (np.array(v).ravel() for v in d.step(x, started, en, q, dq, ref, dref))
        np.testing.assert_array_equal(tau, ref_tau)
        np.testing.assert_array_equal(ctl.get_state()["x"], ref_x)


@pytest.mark.parametrize("mode", MODES)
def test_every_configuration_mode_rolls_and_is_the_design_bit_for_bit(mode, tmp_path):
    d = _design(spec_text(32, MODES[mode], C=[250 + 10 * (k % 4) for k in range(32)]))
    assert _rolled(d), d.kernel.body[:2000]
    _assert_c_is_the_step(d, tmp_path)


@pytest.mark.parametrize("law", LAWS)
def test_every_law_rolls_and_is_the_design_bit_for_bit(law, tmp_path):
    d = _design(spec_text(32, MODES["coupled_error"], LAWS[law]))
    assert _rolled(d)
    _assert_c_is_the_step(d, tmp_path)


def _dense_coupling(mode: str) -> str:
    T = np.eye(32) * 8 + np.random.default_rng(8).uniform(-0.5, 0.5, (32, 32))
    rows = "[" + ", ".join("[" + ", ".join(f"{v:.3f}" for v in row) + "]" for row in T) + "]"
    extra = {"coupled_error": ", alpha: 0.05", "coupled_control": ", lambda: 0.8"}.get(mode, "")
    return f"coupling: {{mode: {mode}, matrix: {rows}{extra}}}"


def test_a_dense_coupling_matrix_and_its_inverse_are_one_table_of_lu_factors(tmp_path):
    """T e and lambda T^-1 f_s: the triangular products and substitutions over one 32 x 32 table (the packed
    LU factors), bit for bit the design."""
    d = _design(spec_text(32, _dense_coupling("coupled_control")))
    assert _rolled(d)
    body = d.kernel.body
    assert re.findall(r"static const many_real (m\d+)\[(\d+)\]", body) == [("m0", "1024")], "one n x n table"
    for loop in (r"for \(j = i; j < 32; j\+\+\)", r"for \(i = 31; i > 0; i--\)",         # U v, then L (U v)
                 r"for \(j = 0; j < i; j\+\+\)", r"for \(i = 31; i >= 0; i--\)"):        # forward, back
        assert re.search(loop, body), loop
    assert "/ m0[(i * 32) + i]" in body, "the back substitution divides by U's diagonal"
    _assert_c_is_the_step(d, tmp_path)


@pytest.mark.parametrize("mode", ["coupled_error", "sync"])
def test_a_dense_g_and_its_inverse_share_the_lu_factors(mode, tmp_path):
    """Configuration modes: sigma (G), tau = A_n G^-1 f_z and f_applied = G A_n^-1 (tau - tauhat), one table."""
    d = _design(spec_text(32, _dense_coupling(mode)))
    assert _rolled(d)
    assert re.findall(r"static const many_real (m\d+)\[(\d+)\]", d.kernel.body) == [("m0", "1024")]
    _assert_c_is_the_step(d, tmp_path)


def test_lu_factors_reproduce_the_matrix_and_solve_it():
    """P L U = B with partial pivoting, on a matrix that needs row exchanges; a singular B has none."""
    rng = np.random.default_rng(3)
    B = rng.uniform(-1, 1, (12, 12))
    B[0, 0] = 0.0
    lu = staged.factor(B)
    L = np.tril(lu.packed, -1) + np.eye(12)
    U = np.triu(lu.packed)
    assert list(lu.p) != list(range(12))
    assert np.allclose((L @ U), B[list(lu.p)], rtol=0, atol=1e-13)
    assert np.all(np.abs(np.tril(lu.packed, -1)) <= 1.0)          # the pivots are the column maxima
    B[3] = B[5]
    assert staged.factor(B) is None


@pytest.mark.parametrize("coupling", [MODES["coupled_control_difference"], _dense_coupling("coupled_control"),
                                      _dense_coupling("coupled_error")],
                         ids=["common_difference", "dense_coupled_control", "dense_coupled_error"])
def test_the_loops_and_the_straight_line_construction_are_one_law(coupling):
    """Staged and straight-line designs of the same spec: the same torques and next states, to rounding
    (a dense T: LU substitutions against the product with numpy's inverse)."""
    text = spec_text(32, coupling, LAWS["finite_time"])
    rolled = _design(text)
    with staged.straight():
        straight = _design(text)
    assert _rolled(rolled) and not _rolled(straight)
    for args in _states(rolled, np.random.default_rng(7)):
        a = np.concatenate([np.array(v).ravel() for v in rolled.step(*args)])
        b = np.concatenate([np.array(v).ravel() for v in straight.step(*args)])
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))


def _statements(body: str) -> int:
    """Statements of a kernel, the lines of its constant tables left out."""
    return sum(1 for line in body.splitlines() if line.rstrip().endswith((";", "{", "}"))
               and not re.match(r"\s+[-0-9(]", line))


def test_the_statement_count_hardly_grows_with_the_axes():
    """Only the tables grow with n, and the transform by a pass per three levels; the straight-line kernel
    grows with n log n."""
    counts = {n: _statements(_design(spec_text(n, MODES["coupled_error"])).kernel.body) for n in (32, 64, 256)}
    assert counts[256] < 2 * counts[32], counts
    with staged.straight():
        straight = _statements(_design(spec_text(64, MODES["coupled_error"])).kernel.body)
    assert straight > 10 * counts[64]


def test_below_the_threshold_the_step_stays_straight_line():
    assert not _rolled(_design(spec_text(staged.ROLL_FROM // 2, MODES["coupled_error"])))


def test_axes_with_different_arithmetic_fall_back_to_straight_line(tmp_path):
    """One axis without a torque limit has no saturation: its body differs, so no loop; still the step."""
    d = _design(spec_text(32, MODES["coupled_error"], limits=[2.0] * 31 + [None]))
    assert not _rolled(d)
    _assert_c_is_the_step(d, tmp_path)


def test_the_estimator_of_a_sensors_section_rolls_too(tmp_path):
    extra = "sensors: {counts_per_rev: 131072, counter_bits: 32, estimator: {type: observer, bandwidth: 600}}"
    text = spec_text(32, MODES["coupled_error_difference"], extra=extra).replace(
        "disturbance_observer: {gain: 2500}\n", "")
    d = _design(text)
    assert _rolled(d) and "for (k = 0; k <" in d.estimator_kernel.body
    ctl = _compiled(d, tmp_path)
    rng = np.random.default_rng(11)
    counts = np.zeros(32, dtype=np.int64)
    for _ in range(20):
        counts += rng.integers(-50, 50, size=32)
        ref = rng.normal(size=32) * 1e-3
        status, tau = ctl.step_counts(counts, ref, np.zeros(32))
        assert status == 0 and np.all(np.isfinite(tau))


@pytest.fixture(scope="module")
def rolled_float_builds(tmp_path_factory):
    """Float builds of 32 axes as loops, one per kind of stage: the transform with reversals and the sum
    (coupled error, Hadamard), matrices over their non-zero entries and over all (common difference: T
    and its dense inverse), the estimator's loops, and a dense T's LU substitutions."""
    extra = "sensors: {counts_per_rev: 131072, counter_bits: 32, estimator: {type: observer, bandwidth: 600}}"
    texts = {"had": spec_text(32, MODES["coupled_error"], real="float"),
             "diff": spec_text(32, MODES["coupled_control_difference"], real="float"),
             "counts": spec_text(32, MODES["coupled_error_difference"], real="float", extra=extra).replace(
                 "disturbance_observer: {gain: 2500}\n", ""),
             "lu": spec_text(32, _dense_coupling("coupled_control"), real="float")}
    builds = []
    for key, text in texts.items():
        d = _design(text.replace("name: many", f"name: many_{key}"))
        assert _rolled(d)
        out = tmp_path_factory.mktemp(key)
        for name, data in codegen.render(d).items():
            (out / name).write_bytes(data)
        builds.append((out, d.spec.name))
    return builds


def test_the_loops_are_misra_clean_and_promote_nothing_to_double(rolled_float_builds, tmp_path):
    """What tests/test_embedded_clean.py and test_embedded_float.py check on the examples, on the loops:
    cppcheck's MISRA C:2012 addon reports nothing (with the generated inline justifications), and gcc,
    clang and arm-none-eabi-gcc compile them with -Wdouble-promotion -Wconversion as errors."""
    harness.need("cppcheck", "gcc", "clang", "arm-none-eabi-gcc")
    warn = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wdouble-promotion",
            "-Wfloat-conversion", "-Wconversion"]
    for build_dir, name in rolled_float_builds:
        proc = subprocess.run(["cppcheck", "-q", "--std=c99", "--enable=warning,style,portability", "--addon=misra",
                               "--error-exitcode=1", "--inline-suppr", str(build_dir / f"{name}.c"),
                               str(build_dir / f"{name}.h")], capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0 and (proc.stdout + proc.stderr).strip() == "", proc.stdout + proc.stderr
        for cc, flags in (("gcc", []), ("clang", []), ("arm-none-eabi-gcc", harness.ARM_FLAGS)):
            harness.run([cc, *flags, *warn, f"-I{build_dir}", "-c", build_dir / f"{name}.c", "-o",
                         tmp_path / f"{name}-{cc}.o"])


def test_gcc_clang_and_tcc_agree_bit_for_bit_on_the_loops(rolled_float_builds, tmp_path):
    """The closed-loop driver of tests/embedded (every torque printed as its IEEE bits) on the loops."""
    for build_dir, name in [b for b in rolled_float_builds if not b[1].endswith("counts")]:
        outputs = {cc: harness.run_host(harness.build_host(build_dir, name, tmp_path / f"{name}-{cc}", cc=cc))
                   for cc in ("gcc", "clang", "tcc")}
        assert len(outputs["gcc"].splitlines()) > 100
        assert outputs["clang"] == outputs["gcc"] and outputs["tcc"] == outputs["gcc"]


def test_the_float_lu_substitutions_are_within_the_roundoff_bound(rolled_float_builds):
    """verify's equivalence checks (the C in float against the design in double, within the running error
    bound of the design's graph) on the dense T's build."""
    build_dir, name = next(b for b in rolled_float_builds if b[1].endswith("_lu"))
    d = _design(spec_text(32, _dense_coupling("coupled_control"), real="float").replace("name: many", f"name: {name}"))
    checks = equivalence.equivalence(d, build_dir)
    assert checks and all(c.passed for c in checks), [c for c in checks if not c.passed]


def test_the_32_roll_web_line_example_is_loops_equivalent_and_tracks(tmp_path):
    """specs/large/web_line32.yaml (outside specs/, whose examples each run the whole verify: at 32 axes
    its margins take minutes): the law and the estimator as loops, verify's equivalence checks, and the
    simulated line within its acceptance."""
    spec = syncgen.load_spec(ROOT / "specs" / "large" / "web_line32.yaml")
    d = syncgen.design(spec)
    assert _rolled(d) and "for (k = 0; k <" in d.estimator_kernel.body
    out = tmp_path / "out"
    out.mkdir()
    for name, data in codegen.render(d).items():
        (out / name).write_bytes(data)
    checks = equivalence.equivalence(d, out)
    assert checks and all(c.passed for c in checks), [c for c in checks if not c.passed]
    metrics = syncgen.simulate(spec).metrics
    limit = spec.acceptance.steady_state_error_max
    assert all(a.steady_state_error <= limit for a in metrics.axes), [a.steady_state_error for a in metrics.axes]
