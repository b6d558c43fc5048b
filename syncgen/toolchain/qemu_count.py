"""Instructions executed on a Cortex-M4F, counted by running the code under QEMU (mps2-an386).

QEMU's mps2-an386 has no cycle-accurate counter (no DWT CYCCNT, and its SysTick follows the host's
clock), so what is measured is instructions: a small TCG plugin, compiled here with the host's C
compiler against the declarations it uses of QEMU's plugin API (version 1, QEMU 7.2's), adds the number of
guest instructions of every translation block each time the block executes, and writes the running
total whenever the block at the address of the driver's `sg_mark()` executes. The driver calls
`sg_mark()` between intervals of its plan; an interval is K calls of one function through the same
loop, so the difference of two intervals of K calls each, one of the measured function and one of a
reference that does nothing, is K times the difference of their bodies: exact and repeatable
(instructions skipped by a failed IT condition count as executed, as on the core, which issues them).

    counts = run_plan(elf, plan_len)          # instructions of each interval of the driver's plan
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..errors import EnvironmentProblem

QEMU = "qemu-system-arm"
QEMU_ARGS = ("-M", "mps2-an386", "-nographic", "-monitor", "none", "-serial", "none",
             "-semihosting-config", "enable=on,target=native")
LINK = ("--specs=nano.specs", "--specs=rdimon.specs", "-Wl,--section-start=.vectors=0x0",
        "-Wl,--defsym=__stack_top=0x20400000")
OBJDUMP = "arm-none-eabi-objdump"
NM = "arm-none-eabi-nm"

# The plugin: the declarations of QEMU's plugin API it uses (include/qemu/qemu-plugin.h, API 1).
PLUGIN_C = r"""
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
typedef uint64_t qemu_plugin_id_t;
struct qemu_plugin_tb;
typedef struct { const char *target_name; struct { int min, cur; } version; } qemu_info_t;
typedef void (*tb_trans_cb)(qemu_plugin_id_t, struct qemu_plugin_tb *);
typedef void (*udata_cb)(unsigned int, void *);
void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t, tb_trans_cb);
void qemu_plugin_register_vcpu_tb_exec_cb(struct qemu_plugin_tb *, udata_cb, int, void *);
void qemu_plugin_register_vcpu_tb_exec_inline(struct qemu_plugin_tb *, int, void *, uint64_t);
size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb *);
uint64_t qemu_plugin_tb_vaddr(const struct qemu_plugin_tb *);
__attribute__((visibility("default"))) int qemu_plugin_version = 1;

static uint64_t executed, mark;
static FILE *out;
/* every translated block: its address, size and executions, so that a cycle model can weight them */
struct block { uint64_t vaddr, n, count; struct block *next; };
static struct block *blocks;

static void at_mark(unsigned int vcpu, void *udata)
{
    struct block *b;
    (void)vcpu; (void)udata;
    fprintf(out, "mark %llu\n", (unsigned long long)executed);
    for (b = blocks; b != NULL; b = b->next)
        if (b->count) fprintf(out, "tb %llx %llu %llu\n", (unsigned long long)b->vaddr,
                              (unsigned long long)b->n, (unsigned long long)b->count);
    fflush(out);
}

static void on_translate(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    struct block *b = calloc(1, sizeof *b);
    (void)id;
    if (b == NULL) abort();
    b->vaddr = qemu_plugin_tb_vaddr(tb);
    b->n = qemu_plugin_tb_n_insns(tb);
    b->next = blocks;
    blocks = b;
    qemu_plugin_register_vcpu_tb_exec_inline(tb, 0, &executed, b->n);
    qemu_plugin_register_vcpu_tb_exec_inline(tb, 0, &b->count, 1);
    if (b->vaddr == mark)
        qemu_plugin_register_vcpu_tb_exec_cb(tb, at_mark, 0, NULL);
}

__attribute__((visibility("default")))
int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info, int argc, char **argv)
{
    int i;
    (void)info;
    for (i = 0; i < argc; i++) {
        if (strncmp(argv[i], "mark=", 5) == 0) mark = strtoull(argv[i] + 5, NULL, 0);
        if (strncmp(argv[i], "out=", 4) == 0) out = fopen(argv[i] + 4, "w");
    }
    if (out == NULL || mark == 0) return 1;
    qemu_plugin_register_vcpu_tb_trans_cb(id, on_translate);
    return 0;
}
"""


def available() -> bool:
    """Whether QEMU, the cross tools and a host C compiler (for the plugin) are on PATH."""
    from .cc import find_cc
    try:
        find_cc()
    except EnvironmentProblem:
        return False
    return all(shutil.which(t) for t in (QEMU, "arm-none-eabi-gcc", OBJDUMP, NM, "timeout"))


def run_tool(cmd: list[str], timeout: float = 120) -> str:
    """Run a tool; its stdout. EnvironmentProblem (with the start of its output) if it fails."""
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise EnvironmentProblem(f"{' '.join(map(str, cmd[:3]))} ... failed: {(proc.stdout + proc.stderr).strip()[:400]}")
    return proc.stdout


def qemu_version() -> str:
    """'7.2.22' (the first line of qemu-system-arm --version)."""
    m = re.search(r"version (\S+)", run_tool([QEMU, "--version"]))
    return m.group(1) if m else "?"


def build_plugin(tmp: Path) -> Path:
    """The counting plugin, compiled for the host into tmp."""
    from .cc import find_cc
    src, lib = tmp / "sg_icount.c", tmp / "sg_icount.so"
    src.write_text(PLUGIN_C)
    run_tool([*find_cc().split(), "-shared", "-fPIC", "-O2", "-fvisibility=hidden", str(src), "-o", str(lib)])
    return lib


def symbol_address(elf: Path, symbol: str) -> int:
    """A function's address (the Thumb bit cleared), from arm-none-eabi-nm."""
    for line in run_tool([NM, str(elf)]).splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[2] == symbol:
            return int(parts[0], 16) & ~1
    raise EnvironmentProblem(f"{symbol} is not in {elf}")


def static_instructions(elf: Path, symbol: str) -> int:
    """The number of instructions in the disassembly of one function (arm-none-eabi-objdump)."""
    text = run_tool([OBJDUMP, "-d", f"--disassemble={symbol}", str(elf)])
    body = text.split(f"<{symbol}>:", 1)[-1]
    return sum(1 for line in body.splitlines() if re.match(r"^\s+[0-9a-f]+:\s+[0-9a-f]{4}", line)
               and not re.search(r"\.(word|short|byte)\b", line))


def run_plan(elf: Path, marks: int, timeout: float = 60, blocks: list | None = None) -> list[int]:
    """Run `elf` under QEMU with the counting plugin; the instructions executed between consecutive
    `sg_mark()` calls (`marks` calls expected, so marks - 1 intervals). When `blocks` is a list, it
    receives for each interval a dict {(block address, instructions): executions in the interval}."""
    if not available():
        raise EnvironmentProblem(f"{QEMU}, arm-none-eabi-gcc/objdump/nm and a host C compiler are needed")
    with tempfile.TemporaryDirectory(prefix="syncgen-icount-") as tmp:
        plugin, log = build_plugin(Path(tmp)), Path(tmp) / "marks.txt"
        mark = symbol_address(elf, "sg_mark")
        run_tool(["timeout", str(int(timeout)), QEMU, *QEMU_ARGS, "-plugin", f"{plugin},mark={mark:#x},out={log}",
                  "-kernel", str(elf)], timeout=timeout + 30)
        totals, snapshots = [], []
        for line in log.read_text().splitlines():
            parts = line.split()
            if parts[0] == "mark":
                totals.append(int(parts[1]))
                snapshots.append({})
            else:
                key = (int(parts[1], 16), int(parts[2]))
                snapshots[-1][key] = snapshots[-1].get(key, 0) + int(parts[3])
    if len(totals) != marks:
        raise EnvironmentProblem(f"expected {marks} marks from {elf.name}, the plugin saw {len(totals)}")
    if blocks is not None:
        blocks.extend({k: v - a.get(k, 0) for k, v in b.items() if v != a.get(k, 0)}
                      for a, b in zip(snapshots, snapshots[1:]))
    return [b - a for a, b in zip(totals, totals[1:])]


RUN_C = r"""
/* interval j: sg_t_plan[j] called `steps` times (the function taken from the table inside, so that
 * every interval's set-up is the same instructions) */
__attribute__((noipa)) static void sg_t_run(unsigned j, unsigned steps)
{
    sg_t_fn f = sg_t_plan[j];
    unsigned k, i;
    for (k = 0; k < steps; k++) {
        for (i = 0; i < SG_T_N; i++) {
            q[i] = sg_t_err[(k * 7u + i * 3u) % 11u];
            dq[i] = sg_t_speed[(k * 5u + i) % 11u];
            ref[i] = (real_t)0;
            dref[i] = (real_t)0;
        }
        (void)f(q, dq, ref, dref, tau);
    }
}
"""


# The driver: after the caller's preamble (which defines real_t, SG_T_N and sg_t_setup(), and the
# functions of the plan, each `int f(q, dq, ref, dref, tau)`), the marker, the loop and main.
DRIVER_C = r"""
typedef int (*sg_t_fn)(const real_t *q, const real_t *dq, const real_t *ref, const real_t *dref, real_t *tau);
void sg_mark(void);
int sg_t_nothing(const real_t *q, const real_t *dq, const real_t *ref, const real_t *dref, real_t *tau);
int sg_t_nothing6(void *s, const real_t *q, const real_t *dq, const real_t *ref, const real_t *dref,
                  real_t *tau);
__attribute__((noipa)) void sg_mark(void) { __asm volatile("" ::: "memory"); }
__attribute__((noipa)) int sg_t_nothing(const real_t *q, const real_t *dq, const real_t *ref,
                                        const real_t *dref, real_t *tau)
{
    (void)q; (void)dq; (void)ref; (void)dref; (void)tau;
    return 0;
}
__attribute__((noipa)) int sg_t_nothing6(void *s, const real_t *q, const real_t *dq, const real_t *ref,
                                         const real_t *dref, real_t *tau)
{
    (void)s; (void)q; (void)dq; (void)ref; (void)dref; (void)tau;
    return 0;
}
static real_t q[SG_T_N], dq[SG_T_N], ref[SG_T_N], dref[SG_T_N], tau[SG_T_N];
/* step k's inputs, from tables so that making them costs the same whatever the real type and values:
 * position errors of -5..5 mrad and speeds of -0.5..0.5 rad/s, varying per axis and step */
static const real_t sg_t_err[11] = {(real_t)-0.005, (real_t)-0.004, (real_t)-0.003, (real_t)-0.002,
    (real_t)-0.001, (real_t)0, (real_t)0.001, (real_t)0.002, (real_t)0.003, (real_t)0.004, (real_t)0.005};
static const real_t sg_t_speed[11] = {(real_t)-0.5, (real_t)-0.4, (real_t)-0.3, (real_t)-0.2, (real_t)-0.1,
    (real_t)0, (real_t)0.1, (real_t)0.2, (real_t)0.3, (real_t)0.4, (real_t)0.5};
"""


def driver_source(preamble: str, functions: str, plan: list[tuple[str, int]]) -> str:
    """The whole driver: `preamble` (includes, real_t, SG_T_N), DRIVER_C, `functions` (sg_t_setup()
    and the functions of the plan), then main, which resets the state (sg_t_setup) and calls
    sg_mark() before each interval of `plan` ((function, calls) pairs, calls < 256 so that loading
    the count is one instruction in every interval) and once more at the end."""
    assert all(0 <= calls < 256 for _, calls in plan) and len(plan) < 256, plan
    table = "static const sg_t_fn sg_t_plan[] = {" + ", ".join(fn for fn, _ in plan) + "};\n"
    body = "".join(f"    sg_t_setup();\n    sg_mark();\n    sg_t_run({j}u, {calls}u);\n"
                   for j, (_, calls) in enumerate(plan))
    return (f"{preamble}\n{DRIVER_C}\n{functions}\n{table}{RUN_C}\nint main(void);\nint main(void)\n{{\n{body}"
            "    sg_t_setup();\n    sg_mark();\n    return 0;\n}\n")


def build_elf(driver: str, sources: list[Path], flags: list[str], out: Path) -> Path:
    """Compile the driver, tests/embedded's start-up (STARTUP_C) and `sources` for mps2-an386."""
    (out.parent / "sg_t_driver.c").write_text(driver)
    (out.parent / "sg_t_startup.c").write_text(STARTUP_C)
    run_tool(["arm-none-eabi-gcc", *flags, *LINK, str(out.parent / "sg_t_startup.c"), str(out.parent / "sg_t_driver.c"),
          *map(str, sources), "-o", str(out), "-lm"])
    return out


# tests/embedded/startup.c: the vector table, the FPU enabled, newlib's _start; a fault exits QEMU with 1
STARTUP_C = r"""
#include <stdint.h>
extern void _start(void);
extern char __stack_top[];
void sg_reset_handler(void);
void sg_fault_handler(void);
typedef void (*sg_vector)(void);
__attribute__((section(".vectors"), used)) static const sg_vector sg_vectors[16] = {
    (sg_vector)(uintptr_t)__stack_top, sg_reset_handler,
    sg_fault_handler, sg_fault_handler, sg_fault_handler, sg_fault_handler, sg_fault_handler, sg_fault_handler,
    sg_fault_handler, sg_fault_handler, sg_fault_handler, sg_fault_handler, sg_fault_handler, sg_fault_handler,
    sg_fault_handler, sg_fault_handler,
};
void sg_reset_handler(void)
{
    volatile uint32_t *const cpacr = (volatile uint32_t *)0xE000ED88u;
    *cpacr |= 0xFu << 20;
    __asm volatile("dsb\n\tisb" ::: "memory");
    _start();
    sg_fault_handler();
}
void sg_fault_handler(void)
{
    register uint32_t op __asm("r0") = 0x18u;
    register uint32_t reason __asm("r1") = 0x20023u;
    __asm volatile("bkpt 0xab" : : "r"(op), "r"(reason) : "memory");
    for (;;) {
    }
}
"""


def per_call(elf: Path, counts: list[int], index: int, reference: int, calls: int, nothing: str) -> float:
    """Instructions of one call of the function of interval `index`: its interval minus the
    `reference` interval (the same number of calls of a wrapper of `nothing`), per call, plus the
    instructions of `nothing` read from the disassembly."""
    return (counts[index] - counts[reference]) / calls + static_instructions(elf, nothing)
