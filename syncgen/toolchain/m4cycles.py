"""A Cortex-M4F cycle estimate from executed instructions: each instruction QEMU ran (the blocks
qemu_count.run_plan reports, with their executions) weighted by its cycle count in the Cortex-M4
Technical Reference Manual (r0p1, table 3-1 "Cortex-M4 instruction set summary", and the FPU's
table 7-1), taking the upper value of each range:

- 1 cycle for data processing, MUL, UMULL/SMULL/UMLAL, IT, NOP, VADD/VSUB/VMUL/VNEG/VABS/VCMP/VCVT/VMOV/VMRS;
- loads and stores 2 (LDRD/STRD 3; the manual's pipelining of neighbouring loads to 1 is not taken),
  LDM/STM/PUSH/POP 1 + registers, VLDM/VSTM/VPUSH/VPOP 1 + words, VLDR/VSTR 2 (3 for a double);
- branches 1 + 3 (the refill upper bound, also for an untaken conditional branch), loads or pops of pc 3 + regs;
- MLA/MLS 2, SDIV/UDIV 12, VDIV/VSQRT 14, VMLA/VMLS/VFMA 3.

It assumes zero-wait-state memory (code and data in SRAM/CCM, or flash wait states hidden by the
ART accelerator) and no interrupt; it leaves out the one-cycle stalls an FPU result can cause
when the next instruction needs it. So it is an estimate with stated assumptions, not a bound:
the measured figure is the instruction count; one cycle per instruction is its floor.
"""

from __future__ import annotations

import re
from bisect import bisect_left
from pathlib import Path

from .qemu_count import OBJDUMP, run_tool

_LINE = re.compile(r"^\s*([0-9a-f]+):\s+(?:[0-9a-f]{4}\s?){1,2}\s+(\S+)\s*(.*)$")
BRANCH_PENALTY = 3


def _registers(operands: str) -> int:
    """Registers in a {list} (ranges like r4-r7 or s16-s31 counted out; dN counts two words)."""
    m = re.search(r"\{([^}]*)\}", operands)
    if not m:
        return 1
    total = 0
    for part in m.group(1).split(","):
        part = part.strip()
        r = re.match(r"([rsd])(\d+)(?:-[rsd](\d+))?$", part)
        words = 2 if part.startswith("d") else 1
        total += words * ((int(r.group(3)) - int(r.group(2)) + 1) if r and r.group(3) else 1)
    return total


def cycles(mnemonic: str, operands: str) -> int:
    """Upper cycle count of one instruction (the module's table)."""
    m = mnemonic.lower().split(".")[0]
    base = re.sub(r"(eq|ne|cs|hs|cc|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le|al)$", "", m) if len(m) > 3 else m
    pc = re.search(r"\bpc\b", operands) is not None
    if base in ("b", "bl", "bx", "blx", "cbz", "cbnz", "tbb", "tbh") or m in ("beq", "bne", "bcs", "bcc", "bmi",
                                                                         "bpl", "bhi", "bls", "bge", "blt",
                                                                         "bgt", "ble", "bvs", "bvc", "bhs", "blo"):
        return 1 + BRANCH_PENALTY
    if base in ("vpush", "vpop", "vldmia", "vldmdb", "vstmia", "vstmdb", "vldm", "vstm"):
        return 1 + _registers(operands)
    if base in ("push", "pop", "ldm", "ldmia", "ldmdb", "stm", "stmia", "stmdb", "ldmfd", "stmfd"):
        return 1 + _registers(operands) + (BRANCH_PENALTY if pc and base.startswith(("pop", "ldm")) else 0)
    if base in ("vldr", "vstr"):
        return 3 if re.match(r"\s*d", operands) else 2
    if base in ("vdiv", "vsqrt"):
        return 14
    if base in ("vmla", "vmls", "vnmla", "vnmls", "vfma", "vfms", "vfnma", "vfnms"):
        return 3
    if base in ("sdiv", "udiv"):
        return 12
    if base in ("mla", "mls"):
        return 2
    if base.startswith(("ldrd", "strd")):
        return 3
    if base.startswith(("ldr", "str", "ldrex", "strex")):
        return 2 + (BRANCH_PENALTY if base.startswith("ldr") and re.match(r"\s*pc\b", operands) else 0)
    return 1


def disassembly(elf: Path) -> tuple[list[int], list[int]]:
    """Sorted instruction addresses of the ELF's code and the cycle count of each."""
    rows = []
    for line in run_tool([OBJDUMP, "-d", str(elf)], timeout=300).splitlines():
        m = _LINE.match(line)
        if m and not m.group(2).startswith("."):
            rows.append((int(m.group(1), 16), cycles(m.group(2), m.group(3))))
    rows.sort()
    return [a for a, _ in rows], [c for _, c in rows]


def estimate(elf: Path, blocks: dict[tuple[int, int], int], code=None) -> int:
    """Cycles of the executed blocks {(address, instructions): executions} under the table."""
    addrs, cost = code or disassembly(elf)
    total = 0
    for (vaddr, n), times in blocks.items():
        i = bisect_left(addrs, vaddr)
        if i + n > len(addrs) or addrs[i] != vaddr:
            raise ValueError(f"block at {vaddr:#x} is not in the disassembly of {elf.name}")
        total += times * sum(cost[i:i + n])
    return total


def function_cycles(elf: Path, symbol: str) -> int:
    """Cycles of one pass through a straight-line function, from its disassembly under the table."""
    text = run_tool([OBJDUMP, "-d", f"--disassemble={symbol}", str(elf)])
    body = text.split(f"<{symbol}>:", 1)[-1]
    return sum(cycles(m.group(2), m.group(3)) for m in map(_LINE.match, body.splitlines())
               if m and not m.group(2).startswith("."))
