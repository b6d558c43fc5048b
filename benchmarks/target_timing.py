"""Target timing (issue 20, item 1): instructions per control step on a Cortex-M4F, counted by running
the cross-compiled step under QEMU (mps2-an386) with a TCG instruction-counting plugin
(syncgen.toolchain.qemu_count), for syncgen's step and CasADi's code of the same law.

    python benchmarks/target_timing.py                      # n = 2 4 8 16 64, both modes, float: about 1-2 min
    python benchmarks/target_timing.py --n 4 --modes coupled_error --reals float double

The implementations are benchmarks/run.py's, from the same sources (benchmarks/c/ glue, `prepare`),
compiled with arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
-std=c99 -O2 -ffp-contract=off and linked into one program per configuration:
  a   syncgen: bench_sg_step -> sg_step, the public API with its finite checks;
  b0  CasADi's CodeGenerator output of the law built with dense matrix products (structure.dense()),
      called through its generated API plus the state copy: CasADi's code for the law as written,
      the baseline of the comparison;
  b   CasADi's CodeGenerator output of d.step (syncgen's structured graph): a/b isolates the emitter.
Each count is the mean over STEPS calls from a fresh state (the same input sequence for every
implementation), of the whole bench_<impl>_step with everything it calls (as callgrind's
--toggle-collect counts on the host), exact: it repeats from run to run.
The share of the rig's period is of 4800 cycles (35 kHz on a 168 MHz part), at 1 cycle per
instruction: a lower bound for a real core (see benchmarks/README.md, "Target timing").
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from syncgen.toolchain import m4cycles, qemu_count  # noqa: E402
from syncgen.toolchain.target import CORTEX_M4F  # noqa: E402

from configs import Config  # noqa: E402
from run import CSRC, prepare  # noqa: E402

STEPS = 100                     # calls per interval
PERIOD_CYCLES = 168_000_000 // 35_000          # 4800
IMPLS = {"a": "bench_sg_step", "b0": "bench_casd_step", "b": "bench_cas_step"}
SOURCES = ("sg.c", "glue_syncgen.c", "cas_step.c", "glue_casadi.c", "casd_step.c", "glue_casadi_dense.c")
FLAGS = [*CORTEX_M4F.flags, "-std=c99", "-O2", "-ffp-contract=off"]
TARGET = 0.8                    # issue 20: the rig (n = 4, coupled error, float) <= 0.8x CasADi (b0)

PREAMBLE = '#include "bench_common.h"\ntypedef breal real_t;\n#define SG_T_N BN\n'


def functions(impls: list[str]) -> str:
    """sg_t_setup(): every implementation's state set to a fresh start (observers 0, not started, enabled)."""
    sets = "".join(f"    bench_{impl}_set(x0, started0, en0);\n" for impl in impls)
    return ("static void sg_t_setup(void)\n{\n    static breal x0[BNX], started0[BNX], en0[BN];\n    int i;\n"
            f"    for (i = 0; i < BN; i++) {{\n        en0[i] = (breal)1;\n    }}\n{sets}}}\n")


def fmaxf_variant(cfg: Config) -> Path:
    """A diagnostic copy of b0's casd_step.c (float only) whose casadi_fmax/casadi_fmin helpers call
    fmaxf/fminf instead of C99's double fmax/fmin (two float-to-double conversions, a soft-double
    compare and a conversion back on this core). Fails if CasADi's text no longer matches."""
    text = (cfg.dir / "casd_step.c").read_text()
    for f in ("fmax", "fmin"):
        old = f"  return {f}(x, y);"
        if text.count(old) != 1:
            raise RuntimeError(f"casd_step.c: {old!r} not found once: CasADi's helper changed")
        text = text.replace(old, f"  return {f}f(x, y);")
    out = cfg.dir / "fmaxf" / "casd_step.c"
    out.parent.mkdir(exist_ok=True)
    out.write_text(text)
    return out


def _compile(cfg: Config, src: Path, obj: Path) -> None:
    qemu_count.run_tool(["arm-none-eabi-gcc", *FLAGS, f"-DBENCH_REAL={cfg.real}", f"-DBN={cfg.n}", f"-DBNX={cfg.nx}",
                     f"-I{cfg.dir}", f"-I{CSRC}", "-c", str(src), "-o", str(obj)], timeout=600)


def build(cfgs: list[Config], jobs: int) -> None:
    """Design, write and cross-compile every configuration's sources (largest first), then link each
    configuration's program (and, for float, the program of the fmaxf variant of b0)."""
    work = []
    for cfg in cfgs:
        prepare(cfg)
        work += [(cfg, src, cfg.dir / (Path(src).stem + ".arm.o"))
                 for src in [cfg.dir / s if (cfg.dir / s).exists() else CSRC / s for s in SOURCES]]
        if cfg.real == "float":
            work.append((cfg, fmaxf_variant(cfg), cfg.dir / "fmaxf" / "casd_step.arm.o"))
    work.sort(key=lambda w: -w[1].stat().st_size)
    with ThreadPoolExecutor(jobs) as pool:
        list(pool.map(lambda w: _compile(*w), work))
    for cfg in cfgs:
        flags = [*FLAGS, f"-DBENCH_REAL={cfg.real}", f"-DBN={cfg.n}", f"-DBNX={cfg.nx}", f"-I{cfg.dir}", f"-I{CSRC}"]
        objs = {obj.relative_to(cfg.dir).as_posix(): obj for c, _, obj in work if c is cfg}
        plan = [("sg_t_nothing", STEPS)] + [(fn, STEPS) for fn in IMPLS.values()]
        main_objs = [o for k, o in objs.items() if "/" not in k]
        cfg.exe = qemu_count.build_elf(qemu_count.driver_source(PREAMBLE, functions(["sg", "cas", "casd"]), plan),
                                       main_objs, flags, cfg.dir / "timing.elf")
        if "fmaxf/casd_step.arm.o" in objs:
            plan = [("sg_t_nothing", STEPS), ("bench_casd_step", STEPS)]
            glue = cfg.dir / "glue_casadi_dense.arm.o"
            qemu_count.build_elf(qemu_count.driver_source(PREAMBLE, functions(["casd"]), plan),
                                 [objs["fmaxf/casd_step.arm.o"], glue], flags, cfg.dir / "fmaxf" / "timing.elf")


def _measure(elf: Path, impls: dict[str, str], cfg: Config, suffix: str = "") -> None:
    """One program: its instructions per step (cfg.ir) and the cycle estimate (cfg.cycles)."""
    blocks: list = []
    counts = qemu_count.run_plan(elf, len(impls) + 2, blocks=blocks)
    code = m4cycles.disassembly(elf)
    ref = m4cycles.estimate(elf, blocks[0], code)
    for i, impl in enumerate(impls, start=1):
        cfg.ir[impl + suffix] = qemu_count.per_call(elf, counts, i, 0, STEPS, "sg_t_nothing")
        cfg.cycles[impl + suffix] = ((m4cycles.estimate(elf, blocks[i], code) - ref) / STEPS
                                     + m4cycles.function_cycles(elf, "sg_t_nothing"))


def count(cfg: Config) -> None:
    """Run the configuration's programs under QEMU: instructions per step of each implementation."""
    cfg.cycles = {}
    _measure(cfg.exe, IMPLS, cfg)
    variant = cfg.dir / "fmaxf" / "timing.elf"
    if variant.exists():
        _measure(variant, {"b0": "bench_casd_step"}, cfg, suffix="f")


def table(cfgs: list[Config]) -> str:
    rows = ["| mode | real | n | a instr/step | b0 instr/step | a/b0 | b0 fmaxf instr/step (diagnostic) | a/b0 fmaxf | "
            "b instr/step | a/b | a share of 4800 cycles at 1 cycle/instr (floor) | b0 share (floor) | "
            "a cycles, TRM estimate | b0 cycles, TRM estimate | a share (TRM estimate) | b0 share (TRM estimate) |",
            "|---" * 16 + "|"]
    for c in cfgs:
        a, b0, b, b0f = c.ir["a"], c.ir["b0"], c.ir["b"], c.ir.get("b0f")
        f = (f"{b0f:.0f} | {a / b0f:.2f}x") if b0f else "- | -"
        ca, cb0 = c.cycles["a"], c.cycles["b0"]
        rows.append(f"| {c.mode} | {c.real} | {c.n} | {a:.0f} | {b0:.0f} | {a / b0:.2f}x | {f} | {b:.0f} | {a / b:.2f}x | "
                    f"{100 * a / PERIOD_CYCLES:.1f}% | {100 * b0 / PERIOD_CYCLES:.1f}% | {ca:.0f} | {cb0:.0f} | "
                    f"{100 * ca / PERIOD_CYCLES:.1f}% | {100 * cb0 / PERIOD_CYCLES:.1f}% |")
    return "\n".join(rows)


def verdict(cfgs: list[Config]) -> str:
    rig = [c for c in cfgs if (c.mode, c.n, c.real) == ("coupled_error", 4, "float")]
    if not rig:
        return "Issue-20 target (n = 4, coupled_error, float: a/b0 <= 0.8x): not measured in this run."
    r = rig[0].ir["a"] / rig[0].ir["b0"]
    return (f"Issue-20 target (n = 4, coupled_error, float: a/b0 <= {TARGET}x): "
            f"{r:.2f}x, {'reached' if r <= TARGET else 'NOT reached'}.")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[2, 4, 8, 16, 64])
    ap.add_argument("--modes", nargs="+", default=["coupled_error", "coupled_control"])
    ap.add_argument("--reals", nargs="+", default=["float"])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", type=Path, help="also write the counts to this file")
    args = ap.parse_args(argv)
    if not qemu_count.available():
        print("needs qemu-system-arm, arm-none-eabi-gcc (with newlib) and a host C compiler", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="syncgen-target-timing-") as tmp:
        cfgs = [Config(mode, n, real, Path(tmp) / f"{mode}_{n}_{real}")
                for mode in args.modes for real in args.reals for n in args.n]
        build(cfgs, args.jobs)
        for cfg in cfgs:
            count(cfg)
    print(f"Cortex-M4F instructions per step, QEMU {qemu_count.qemu_version()} mps2-an386 with an "
          f"instruction-counting TCG plugin; arm-none-eabi-gcc {' '.join(FLAGS)}; mean of {STEPS} steps from a fresh state.\n")
    print(table(cfgs))
    print(f"\n{verdict(cfgs)}")
    if args.json:
        args.json.write_text(json.dumps([{"mode": c.mode, "n": c.n, "real": c.real, "instructions": c.ir, "cycles_estimate": c.cycles}
                                              for c in cfgs], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
