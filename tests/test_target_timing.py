"""Instructions per step on a Cortex-M4F, counted under QEMU (syncgen.toolchain.qemu_count, the
cycle estimate of syncgen.toolchain.m4cycles, and the line `syncgen build` prints): the count is
what it claims to be. Counts are exact, so the assertions are equalities; nothing is timed."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from embedded import harness
from syncgen.toolchain import m4cycles, qemu_count, target

ROOT = Path(__file__).resolve().parent.parent
K = 50
FLAGS = [*target.CORTEX_M4F.flags, "-std=c99", "-O2", "-ffp-contract=off"]
TINY = """typedef float real_t;
#define SG_T_N 4
"""
TINY_FUNCTIONS = """static void sg_t_setup(void) { }
__attribute__((noipa)) int sg_t_tiny(const real_t *q, const real_t *dq, const real_t *ref, const real_t *dref,
                                     real_t *tau)
{
    (void)ref; (void)dref;
    tau[0] = q[0] + dq[0];
    tau[1] = q[1] * dq[1];
    return 0;
}
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A program whose plan runs a known straight-line function K, 2K and 3K times."""
    harness.need("arm-none-eabi-gcc", "qemu-system-arm")
    plan = [("sg_t_nothing", K), ("sg_t_tiny", K), ("sg_t_tiny", 2 * K), ("sg_t_tiny", 3 * K)]
    out = tmp_path_factory.mktemp("tiny") / "tiny.elf"
    elf = qemu_count.build_elf(qemu_count.driver_source(TINY, TINY_FUNCTIONS, plan), [], FLAGS, out)
    blocks: list = []
    counts = qemu_count.run_plan(elf, len(plan) + 1, blocks=blocks)
    return elf, counts, blocks


def test_a_function_run_twice_as_often_counts_twice_the_loop(tiny):
    _, counts, _ = tiny
    once = counts[2] - counts[1]          # K more calls of the loop body (inputs + call of tiny)
    assert once > 0
    assert counts[3] - counts[2] == once, "each further K calls add exactly the same instructions"
    assert once % K == 0, "a whole number of instructions per loop iteration"


def test_a_known_function_counts_the_instructions_of_its_disassembly(tiny):
    elf, counts, _ = tiny
    disassembled = qemu_count.static_instructions(elf, "sg_t_tiny")
    assert 4 <= disassembled < 20          # vldr x4, vadd, vmul, vstr x2, movs, bx: readable by eye
    assert qemu_count.per_call(elf, counts, 1, 0, K, "sg_t_nothing") == disassembled
    assert qemu_count.static_instructions(elf, "sg_t_nothing") == 2     # movs r0, #0; bx lr


def test_the_cycle_estimate_weights_what_ran(tiny):
    elf, _, blocks = tiny
    code = m4cycles.disassembly(elf)
    per_call = (m4cycles.estimate(elf, blocks[1], code) - m4cycles.estimate(elf, blocks[0], code)) / K \
        + m4cycles.function_cycles(elf, "sg_t_nothing")
    assert per_call == m4cycles.function_cycles(elf, "sg_t_tiny")
    assert m4cycles.function_cycles(elf, "sg_t_nothing") == 1 + 4       # movs, bx lr (1 + refill 3)


@pytest.mark.parametrize("insn, cycles", [
    (("vadd.f32", "s15, s14, s15"), 1), (("vdiv.f32", "s0, s1, s2"), 14), (("vsqrt.f32", "s0, s0"), 14),
    (("ldr", "r3, [r0, #4]"), 2), (("pop", "{r4, r5, r6, pc}"), 1 + 4 + 3), (("vpush", "{s16-s21}"), 1 + 6),
    (("vldr", "d7, [r3]"), 3), (("bne.n", "8390 <f+0x10>"), 4), (("movs", "r0, #0"), 1), (("sdiv", "r0, r1, r2"), 12),
])
def test_the_cycle_table(insn, cycles):
    assert m4cycles.cycles(*insn) == cycles


def test_the_step_count_repeats_exactly():
    harness.need("arm-none-eabi-gcc", "qemu-system-arm")
    build = ROOT / "generated" / "paper4_finite_time"
    first, second = target.step_timing(build), target.step_timing(build)
    assert first == second
    assert first.instructions > 100 and first.cycles >= first.instructions


def _cli_build(tmp_path, env):
    return subprocess.run([sys.executable, "-m", "syncgen.cli", "build", str(ROOT / "specs" / "gantry2.yaml"),
                           "-o", str(tmp_path)], capture_output=True, text=True, env=env, timeout=300)


def test_build_prints_the_step_instructions(tmp_path):
    harness.need("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm", "qemu-system-arm")
    r = _cli_build(tmp_path, dict(os.environ))
    assert r.returncode == 0, r.stderr
    expected = target.step_timing(tmp_path / "gantry2")
    line = [ln for ln in r.stdout.splitlines() if ln.startswith("cortex-m4f step: ")]
    assert len(line) == 1, r.stdout
    assert re.match(rf"cortex-m4f step: {expected.instructions:.0f} instructions \(counted under QEMU mps2-an386, "
                    rf"mean of 100 steps from init\), about {expected.cycles:.0f} cycles", line[0]), line[0]


def test_build_without_qemu_is_silent_about_it(tmp_path):
    """PATH with every tool of the system's PATH but qemu-system-arm: the footprint, no step count."""
    harness.need("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm")
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for d in os.environ["PATH"].split(os.pathsep):
        if not os.path.isdir(d):
            continue
        for name in os.listdir(d):
            link = bin_dir / name
            if not name.startswith("qemu-system-") and not link.exists() and not link.is_symlink():
                link.symlink_to(Path(d) / name)
    r = _cli_build(tmp_path / "out", {**os.environ, "PATH": str(bin_dir)})
    assert r.returncode == 0, r.stderr
    assert any(ln.startswith("cortex-m4f (arm-none-eabi-gcc -O2): code ") for ln in r.stdout.splitlines()), r.stdout
    assert "instructions" not in r.stdout and "QEMU" not in r.stdout, r.stdout
