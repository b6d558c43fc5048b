"""The system C compiler: finding it and running it."""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from ..errors import EnvironmentProblem

STRICT = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror")
# identical results across gcc, clang and tcc: no fused multiply-add
PORTABLE = ("-ffp-contract=off",)


@dataclass(frozen=True)
class CompileError(Exception):
    command: str
    output: str

    def __str__(self) -> str:
        return f"compilation failed: {self.command}\n{self.output}"


def find_cc() -> str:
    """$CC, else cc, gcc or clang on PATH. Raises EnvironmentProblem (exit 3) if there is none."""
    chosen = os.environ.get("CC", "").strip()
    if chosen:
        if shutil.which(chosen.split()[0]):
            return chosen
        raise EnvironmentProblem(f"the C compiler {chosen.split()[0]!r} named by $CC ({chosen!r}) was not found; "
                                 "set $CC to an installed compiler, or unset it to use cc, gcc or clang; "
                                 "this command compiles the generated code")
    for cc in ("cc", "gcc", "clang"):
        if shutil.which(cc):
            return cc
    raise EnvironmentProblem("no C compiler found: none of cc, gcc, clang is on PATH (install gcc or clang, "
                             "or set $CC); this command compiles the generated code")


def compile_c(sources: list[Path], output: Path, cc: str | None = None, flags: tuple[str, ...] = (),
              libs: tuple[str, ...] = ("-lm",)) -> None:
    """Compile and link `sources` into `output`; raises CompileError with the compiler's words."""
    cc = cc or find_cc()
    cmd = cc.split() + list(flags) + [str(s) for s in sources] + ["-o", str(output)] + list(libs)
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except FileNotFoundError:
        raise EnvironmentProblem(f"the C compiler {cc!r} could not be run") from None
    if proc.returncode != 0 or proc.stderr.strip():
        raise CompileError(" ".join(cmd), (proc.stdout + proc.stderr).strip())
