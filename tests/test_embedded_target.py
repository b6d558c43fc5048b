"""The generated controller on a Cortex-M4F: cross-compiled with tests/embedded/driver.c and
startup.c, run under QEMU (mps2-an386), its torques compared with the x86 build of the same driver;
and the footprint `syncgen build` reports for that target (syncgen.toolchain.target)."""

import os
import subprocess
import sys

import numpy as np
import pytest

import syncgen
from syncgen.toolchain import target

from conftest import ROOT
from embedded import harness

# Torque tolerance between the Cortex-M4F (newlib) and x86 (glibc) builds, relative to each axis's
# peak torque over the run. Everything but the libm calls is IEEE-exact on both with
# -ffp-contract=off (the driver's plant uses only + - * /): the specs whose step calls only sqrt,
# fabs, fmin and fmax (correctly rounded everywhere) agree bit for bit. powf/pow may differ in the
# last bit, and the high-gain loop (the observer's L C a is ~800 N m/rad) carries such a difference
# into later torques: with rho = 0.7 (powf) the measured difference is 2.4e-5 of the peak torque
# (about 1e-4 N m). Tolerances: 1e-3 of the peak in float (40x that), 1e-9 in double.
RTOL = {"float": 1e-3, "double": 1e-9}

COMMITTED = ["paper4_coupled_error", "paper4_coupled_control", "paper4_finite_time"]


@pytest.fixture(scope="module")
def powf_build(tmp_path_factory):
    """A float finite-time controller with rho = 0.7: the step calls powf (libms differ there)."""
    tmp = tmp_path_factory.mktemp("powf")
    path = harness.spec_variant(ROOT / "specs" / "paper4_finite_time.yaml", tmp, "emb_powf",
                                replace=((r"rho: 0\.5", "rho: 0.7"),))
    out = syncgen.build(syncgen.load_spec(path), tmp / "out")
    assert "powf(" in (out / "emb_powf.c").read_text()
    return out


def _builds(powf_build):
    return [(ROOT / "generated" / n, n) for n in COMMITTED] + [(powf_build, "emb_powf")]


@pytest.mark.parametrize("which", COMMITTED + ["emb_powf"])
def test_cortex_m4f_under_qemu_matches_x86(which, powf_build, tmp_path):
    build_dir, name = next(b for b in _builds(powf_build) if b[1] == which)
    real = harness.real_of(build_dir)
    arm = harness.parse(harness.run_qemu(harness.build_arm(build_dir, name, tmp_path / "prog.elf")), real)
    x86 = harness.parse(harness.run_host(harness.build_host(build_dir, name, tmp_path / "host")), real)
    assert np.array_equal(arm[0], x86[0]) and np.all(arm[0] == 0), "a step failed on one of the targets"
    peak = np.max(np.abs(x86[1]), axis=0)
    assert np.all(peak > 0)
    diff = np.abs(arm[1] - x86[1]) / peak
    assert diff.max() <= RTOL[real], f"{name}: Cortex-M4F vs x86 torque difference {diff.max():.3g} of peak"
    assert np.allclose(arm[2], x86[2], rtol=0, atol=1e-6 if real == "float" else 1e-12)


def test_a_fault_ends_qemu_with_status_1(tmp_path):
    """The start-up file's fault handler exits through semihosting instead of hanging."""
    harness.need("arm-none-eabi-gcc", "qemu-system-arm")
    src = tmp_path / "fault.c"
    src.write_text("int main(void)\n{\n    void (*f)(void) = (void (*)(void))0xFFFFFFF0u;\n    f();\n"
                   "    return 0;\n}\n")
    harness.run(["arm-none-eabi-gcc", *harness.ARM_FLAGS, "-O0", *harness.ARM_LINK, harness.STARTUP, src,
                 "-o", tmp_path / "fault.elf"])
    proc = subprocess.run(["timeout", "30", *harness.QEMU, str(tmp_path / "fault.elf")], capture_output=True,
                          timeout=60)
    assert proc.returncode == 1


def test_footprint_on_cortex_m4f():
    harness.need("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm")
    double = target.measure(ROOT / "generated" / "paper4_coupled_error")
    single = target.measure(ROOT / "generated" / "paper4_finite_time")
    for fp in (double, single):
        assert fp.data == 0, "the controller has no global or static data"
        assert 0 < fp.code < 16384 and fp.stack_bounded and 0 < fp.step_stack < 1024, fp
    assert double.soft_double and not single.soft_double
    assert set(single.step_calls) <= {"sqrtf", "fabsf", "fmaxf", "fminf", "memset", "memcpy"}
    line = double.line()
    assert line.startswith("cortex-m4f (arm-none-eabi-gcc -O2): code ") and "step stack" in line


def _cli_build(tmp_path, env):
    return subprocess.run([sys.executable, "-m", "syncgen.cli", "build", str(ROOT / "specs" / "gantry2.yaml"),
                           "-o", str(tmp_path)], capture_output=True, text=True, env=env, timeout=300)


def test_build_reports_the_footprint_when_the_cross_compiler_is_there(tmp_path):
    harness.need("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm")
    r = _cli_build(tmp_path, dict(os.environ))
    assert r.returncode == 0, r.stderr
    fp = target.measure(tmp_path / "gantry2")
    assert fp.line() in r.stdout.splitlines()


def test_build_is_silent_about_the_footprint_without_it(tmp_path):
    r = _cli_build(tmp_path, {**os.environ, "PATH": str(tmp_path / "no-tools-here")})
    assert r.returncode == 0, r.stderr
    assert "cortex-m4f" not in r.stdout + r.stderr
