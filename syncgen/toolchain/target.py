"""The generated controller on an embedded target: code size, data size and the step's stack.

Measured with the target's cross compiler when it is installed (for a Cortex-M4F:
arm-none-eabi-gcc, -size and -nm from Debian's gcc-arm-none-eabi, with libnewlib-arm-none-eabi for
<math.h>): `<name>.c` is compiled alone with the target's flags; arm-none-eabi-size gives the
sections, -fstack-usage -fcallgraph-info=su the stack frame of every function of the file and who
calls whom, and arm-none-eabi-nm -u the functions it needs from the libraries. When qemu-system-arm
is installed too, the step's instructions are counted by running it (`step_timing`, qemu_count),
with a cycle estimate from the core's instruction timings (m4cycles).

    fp = syncgen.target.measure("generated/paper4_coupled_error")
    print(fp.line())    # cortex-m4f (arm-none-eabi-gcc -O2): code 3576 B, data 0 B, step stack 352 B ...
    syncgen.toolchain.target.step_timing("generated/paper4_coupled_error").instructions   # 11426
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..errors import EnvironmentProblem
from . import m4cycles, qemu_count
from .cc import CompileError, PORTABLE, STRICT


@dataclass(frozen=True)
class Target:
    """A cross toolchain and the flags that select the core."""
    name: str
    cc: str
    size: str
    nm: str
    flags: tuple[str, ...]


CORTEX_M4F = Target("cortex-m4f", "arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm",
                    ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"))

# run-time helpers that mean double-precision arithmetic in software on an ARM EABI target
_SOFT_DOUBLE = re.compile(r"^__aeabi_(d\w*|f2d|[il]2d|ui2d|ul2d)$")


@dataclass(frozen=True)
class Footprint:
    """What `<name>.c` costs on a target (bytes). The stack figure counts the frames of the
    step's deepest call chain inside the file; the library functions the step calls (`step_calls`,
    e.g. sqrtf) add their own, small, frames on top."""
    target: str
    command: str                  # compiler and optimization level used
    code: int                     # .text (code and constants) of the object file
    data: int                     # .data (initialized) + .bss (zeroed): 0, the controller has no globals
    step_stack: int               # deepest stack of <name>_step (a sensors build: _step_counts) through the file
    stack_bounded: bool           # every frame on that chain is static (no alloca, no VLA)
    step_calls: tuple[str, ...]   # library functions the step calls (beside compiler run-time helpers)
    undefined: tuple[str, ...]    # every symbol the object needs from the libraries (arm-none-eabi-nm -u)

    @property
    def soft_double(self) -> tuple[str, ...]:
        """The double-precision run-time helpers called: empty for a real: float build."""
        return tuple(s for s in self.undefined if _SOFT_DOUBLE.match(s))

    def line(self) -> str:
        libs = [f for f in self.step_calls if not _SOFT_DOUBLE.match(f)]
        text = (f"{self.target} ({self.command}): code {self.code} B, data {self.data} B, "
                f"step stack {self.step_stack} B" + ("" if self.stack_bounded else " (unbounded)"))
        if libs:
            text += f" + library calls ({', '.join(libs)})"
        if self.soft_double:
            text += "; double arithmetic in software (real: float avoids it)"
        return text


def available(target: Target = CORTEX_M4F) -> bool:
    """Whether the target's compiler, size and nm are on PATH."""
    return all(shutil.which(tool) for tool in (target.cc, target.size, target.nm))


def _run(cmd: list[str]) -> str:
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    except FileNotFoundError:
        raise EnvironmentProblem(f"{cmd[0]} could not be run") from None
    if proc.returncode != 0 or (cmd[0].endswith("gcc") and proc.stderr.strip()):
        raise CompileError(" ".join(cmd), (proc.stdout + proc.stderr).strip())
    return proc.stdout


def _call_graph(ci_text: str) -> tuple[dict[str, tuple[int, bool] | None], dict[str, list[str]]]:
    """Nodes (title -> (frame bytes, static) or None for an external function) and edges of a
    gcc -fcallgraph-info=su file (VCG format)."""
    nodes: dict[str, tuple[int, bool] | None] = {}
    edges: dict[str, list[str]] = {}
    for m in re.finditer(r'node: \{ title: "([^"]+)" label: "([^"]*)"', ci_text):
        frame = re.search(r"\\n(\d+) bytes \(([a-z,]+)\)", m.group(2))
        nodes[m.group(1)] = (int(frame.group(1)), frame.group(2) == "static") if frame else None
    for m in re.finditer(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', ci_text):
        edges.setdefault(m.group(1), []).append(m.group(2))
    return nodes, edges


def _deepest(root: str, nodes, edges, seen: tuple[str, ...] = ()) -> tuple[int, bool, set[str]]:
    """Stack of root's deepest call chain, whether every frame on it is static, and the library
    functions reached."""
    if root in seen:
        raise ValueError(f"recursion through {root}: the stack is unbounded")
    own = nodes.get(root)
    if own is None:                       # a library function: its frame is not known here
        return 0, True, {root}
    deepest, bounded, libs = 0, True, set()
    for callee in edges.get(root, []):
        depth, ok, reached = _deepest(callee, nodes, edges, seen + (root,))
        deepest, bounded, libs = max(deepest, depth), bounded and ok, libs | reached
    return own[0] + deepest, own[1] and bounded, libs


def measure(build_dir: str | Path, target: Target = CORTEX_M4F, opt: str = "-O2") -> Footprint:
    """Compile `build_dir`'s controller for `target` and measure it. Raises EnvironmentProblem when
    the tools are missing and CompileError when the compilation fails."""
    build_dir = Path(build_dir)
    if not available(target):
        raise EnvironmentProblem(f"{target.cc} (and {target.size}, {target.nm}) are needed to measure "
                                 f"the controller for {target.name}")
    name = json.loads((build_dir / "manifest.json").read_text())["name"]
    with tempfile.TemporaryDirectory(prefix="syncgen-target-") as tmp:
        obj = Path(tmp) / f"{name}.o"
        _run([target.cc, *target.flags, *STRICT, *PORTABLE, opt, "-fstack-usage", "-fcallgraph-info=su",
              f"-I{build_dir}", "-c", str(build_dir / f"{name}.c"), "-o", str(obj)])
        sizes = _run([target.size, "-A", str(obj)])
        section = {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.\S+)\s+(\d+)", sizes, re.M)}
        undefined = _run([target.nm, "-u", str(obj)])
        nodes, edges = _call_graph(obj.with_suffix(".ci").read_text())
    counts = f"int {name}_step_counts(" in (build_dir / f"{name}.h").read_text()
    stack, bounded, step_calls = _deepest(f"{name}_step_counts" if counts else f"{name}_step", nodes, edges)
    code = sum(v for k, v in section.items() if k.startswith((".text", ".rodata")))
    data = sum(v for k, v in section.items() if k.startswith((".data", ".bss")))
    return Footprint(target=target.name, command=f"{target.cc} {opt}", code=code, data=data,
                     step_stack=stack, stack_bounded=bounded, step_calls=tuple(sorted(step_calls)),
                     undefined=tuple(sorted(line.split()[-1] for line in undefined.splitlines() if line.strip())))


STEP_CALLS = 100          # calls of the step (and of the reference) counted per measurement


def _step_functions(name: str, upper: str, counts: bool = False) -> tuple[str, str]:
    """The driver's preamble and functions for `<name>_step`: a reference wrapper that calls a
    function doing nothing with the step's six arguments, and the same wrapper calling the step.
    With `counts` (a sensors build) the step is `<name>_step_counts`, fed counter values made from the
    driver's q (1000 counts per unit) by both wrappers alike, so that the difference is the step's."""
    preamble = f'#include "{name}.h"\ntypedef {name}_real real_t;\n#define SG_T_N {upper}_N_AXES\n'
    args = "const real_t *q, const real_t *dq, const real_t *ref, const real_t *dref, real_t *tau"
    functions = f"static {name}_state sg_t_st;\nstatic void sg_t_setup(void) {{ {name}_init(&sg_t_st); }}\n"
    if not counts:
        return preamble, functions + (
            f"static int sg_t_ref({args}) {{ return sg_t_nothing6(&sg_t_st, q, dq, ref, dref, tau); }}\n"
            f"static int sg_t_step({args}) {{ return {name}_step(&sg_t_st, q, dq, ref, dref, tau); }}\n")
    make = ("    uint32_t c[SG_T_N];\n    int i;\n    (void)dq;\n"
            "    for (i = 0; i < SG_T_N; i++) { c[i] = (uint32_t)(int32_t)(q[i] * (real_t)1000); }\n")
    return preamble, functions + (
        f"static int sg_t_ref({args})\n{{\n{make}"
        "    return sg_t_nothing6(&sg_t_st, (const real_t *)(const void *)c, dq, ref, dref, tau);\n}\n"
        f"static int sg_t_step({args})\n{{\n{make}    return {name}_step_counts(&sg_t_st, c, ref, dref, tau);\n}}\n")


@dataclass(frozen=True)
class StepTiming:
    """One call of `<name>_step` on a Cortex-M4F, the mean over STEP_CALLS steps from a fresh state."""
    instructions: float           # counted under QEMU: exact, repeatable
    cycles: float                 # m4cycles' estimate (TRM timings, zero wait states): not a measurement


def step_timing(build_dir: str | Path, target: Target = CORTEX_M4F, opt: str = "-O2") -> StepTiming:
    """Instructions per call of `<name>_step` on a Cortex-M4F (the footprint's flags), counted by
    running it STEP_CALLS times from a fresh `<name>_init` under QEMU (qemu_count): the mean over
    those steps of the driver's input sequence, including the library functions the step calls;
    and the cycles m4cycles estimates for the same executed instructions."""
    build_dir = Path(build_dir)
    name = json.loads((build_dir / "manifest.json").read_text())["name"]
    counts = f"int {name}_step_counts(" in (build_dir / f"{name}.h").read_text()
    preamble, functions = _step_functions(name, name.upper(), counts)
    plan = [("sg_t_ref", STEP_CALLS), ("sg_t_step", STEP_CALLS)]
    with tempfile.TemporaryDirectory(prefix="syncgen-steptime-") as tmp:
        elf = qemu_count.build_elf(qemu_count.driver_source(preamble, functions, plan),
                                   [build_dir / f"{name}.c"],
                                   [*target.flags, "-std=c99", opt, *PORTABLE, f"-I{build_dir}"], Path(tmp) / "t.elf")
        blocks: list = []
        counts = qemu_count.run_plan(elf, len(plan) + 1, blocks=blocks)
        code = m4cycles.disassembly(elf)
        cycles = ((m4cycles.estimate(elf, blocks[1], code) - m4cycles.estimate(elf, blocks[0], code)) / STEP_CALLS
                  + m4cycles.function_cycles(elf, "sg_t_nothing6"))
        return StepTiming(qemu_count.per_call(elf, counts, 1, 0, STEP_CALLS, "sg_t_nothing6"), cycles)


def _timing_text(build_dir: str | Path, target: Target) -> str:
    """A second line, 'cortex-m4f step: N instructions ...', when QEMU can run the target; ''
    otherwise (silent, as the footprint is without the cross compiler)."""
    if target is not CORTEX_M4F or not qemu_count.available():
        return ""
    try:
        t = step_timing(build_dir, target)
    except (CompileError, EnvironmentProblem, OSError, ValueError, subprocess.SubprocessError) as exc:
        return f"\n{target.name} step: instructions not measured ({str(exc).splitlines()[0]})"
    return (f"\n{target.name} step: {t.instructions:.0f} instructions (counted under QEMU mps2-an386, mean of "
            f"{STEP_CALLS} steps from init), about {t.cycles:.0f} cycles (Cortex-M4 TRM timings, zero wait states)")


def summary(build_dir: str | Path, target: Target = CORTEX_M4F) -> str | None:
    """The footprint as one line for `syncgen build`, and the step's instruction count on a second
    line when QEMU is installed; None when the target's tools are absent."""
    if not available(target):
        return None
    try:
        return measure(build_dir, target).line() + _timing_text(build_dir, target)
    except (CompileError, EnvironmentProblem, ValueError) as exc:
        return f"{target.name}: not measured ({str(exc).splitlines()[0]})"
