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


def test_a_dense_coupling_matrix_is_a_loop_over_a_table(tmp_path):
    rng = np.random.default_rng(5)
    T = np.eye(32) * 8 + rng.uniform(-0.5, 0.5, (32, 32))
    rows = "[" + ", ".join("[" + ", ".join(f"{v:.3f}" for v in row) + "]" for row in T) + "]"
    d = _design(spec_text(32, f"coupling: {{mode: coupled_control, matrix: {rows}, lambda: 0.8}}"))
    assert _rolled(d)
    assert re.search(r"for \(j = 0; j < 32; j\+\+\)", d.kernel.body), "the dense product as a loop"
    _assert_c_is_the_step(d, tmp_path)


def test_the_loops_and_the_straight_line_construction_are_one_law():
    """Staged and straight-line designs of the same spec: the same torques and next states, to rounding."""
    text = spec_text(32, MODES["coupled_control_difference"], LAWS["finite_time"])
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
    and its dense inverse), and the estimator's loops."""
    extra = "sensors: {counts_per_rev: 131072, counter_bits: 32, estimator: {type: observer, bandwidth: 600}}"
    texts = {"had": spec_text(32, MODES["coupled_error"], real="float"),
             "diff": spec_text(32, MODES["coupled_control_difference"], real="float"),
             "counts": spec_text(32, MODES["coupled_error_difference"], real="float", extra=extra).replace(
                 "disturbance_observer: {gain: 2500}\n", "")}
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
    for build_dir, name in rolled_float_builds[:2]:
        outputs = {cc: harness.run_host(harness.build_host(build_dir, name, tmp_path / f"{name}-{cc}", cc=cc))
                   for cc in ("gcc", "clang", "tcc")}
        assert len(outputs["gcc"].splitlines()) > 100
        assert outputs["clang"] == outputs["gcc"] and outputs["tcc"] == outputs["gcc"]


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
