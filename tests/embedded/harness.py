"""Building and running tests/embedded/driver.c against a generated controller: on the host with
gcc, clang or tcc, and on a Cortex-M4F under QEMU (EMBEDDED.md's recipe). Shared by the
tests/test_embedded_*.py files; the tools are required (CI installs them), never skipped."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
DRIVER = HERE / "driver.c"
STARTUP = HERE / "startup.c"

# tool -> the Debian package that provides it (the README's set-up line installs them)
PACKAGES = {"gcc": "gcc", "clang": "clang", "tcc": "tcc", "cppcheck": "cppcheck", "cmake": "cmake",
            "make": "make", "arm-none-eabi-gcc": "gcc-arm-none-eabi libnewlib-arm-none-eabi",
            "arm-none-eabi-size": "gcc-arm-none-eabi", "arm-none-eabi-nm": "gcc-arm-none-eabi",
            "qemu-system-arm": "qemu-system-arm"}

ARM_FLAGS = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"]
ARM_LINK = ["--specs=nano.specs", "--specs=rdimon.specs", "-Wl,--section-start=.vectors=0x0",
            "-Wl,--defsym=__stack_top=0x20400000"]
QEMU = ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-monitor", "none", "-serial", "none",
        "-semihosting-config", "enable=on,target=native", "-kernel"]
COMMON = ["-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror"]
GNU_WARNINGS = ["-Wpedantic", "-Wdouble-promotion"]      # gcc and clang (tcc knows neither)


def need(*tools: str) -> None:
    """Fail (not skip) when a tool is missing: the test suite promises these tools."""
    for tool in tools:
        if shutil.which(tool) is None:
            pytest.fail(f"{tool} is not installed (Debian: apt-get install {PACKAGES.get(tool, tool)}): "
                        "run the README's set-up command")


def run(cmd: list[str], timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout, **kw)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))}\n{proc.stdout}\n{proc.stderr}"
    return proc


def task_start(build_dir: Path) -> list[str]:
    """For a task-mode build: start inside the domain (its operating point) on the task reference."""
    manifest = json.loads((build_dir / "manifest.json").read_text())
    if not manifest["mode"].startswith("task"):
        return []
    import syncgen
    d = syncgen.design(syncgen.load_spec(ROOT / "specs" / manifest["spec"]), emit_c=False)
    q0 = list(d.operating_point)
    ref0 = [float(v) for v in np.array(d.h(q0)).ravel()]
    return [f"-DSG_Q0={','.join(map(repr, q0))}", f"-DSG_REF0={','.join(map(repr, ref0))}"]


def driver_defines(build_dir: Path, name: str, offset: float = 0.0) -> list[str]:
    # a supervised controller may trip on the driver's plant (status FAULT, the safe output): a defined outcome
    supervised = f"#define {name.upper()}_FAULT 3" in (Path(build_dir) / f"{name}.h").read_text()
    return [f"-I{build_dir}", f'-DSG_HEADER="{name}.h"', f"-DSG_NAME={name}", f"-DSG_UPPER={name.upper()}",
            f"-DSG_OFFSET={offset!r}", *task_start(build_dir), *(["-DSG_FAULT_OK"] if supervised else [])]


def build_host(build_dir: Path, name: str, out: Path, cc: str = "gcc") -> Path:
    """The driver and the controller, compiled for the host with `cc` (strict, no FMA)."""
    need(cc)
    run([cc, *COMMON, *(GNU_WARNINGS if cc != "tcc" else []), *driver_defines(build_dir, name),
         DRIVER, build_dir / f"{name}.c", "-o", out, "-lm"])
    return out


def build_arm(build_dir: Path, name: str, out: Path) -> Path:
    """The driver, the start-up file and the controller, linked for a Cortex-M4F on QEMU's mps2-an386."""
    need("arm-none-eabi-gcc")
    run(["arm-none-eabi-gcc", *ARM_FLAGS, *COMMON, *GNU_WARNINGS,
         *driver_defines(build_dir, name), *ARM_LINK, STARTUP, DRIVER, build_dir / f"{name}.c", "-o", out, "-lm"])
    return out


def run_host(exe: Path) -> str:
    return run([exe], timeout=60).stdout


def run_qemu(elf: Path) -> str:
    """Run a Cortex-M4F program under QEMU (always with a timeout): its semihosting output."""
    need("qemu-system-arm", "timeout")
    return run(["timeout", "60", *QEMU, elf], timeout=90).stdout


def real_of(build_dir: Path) -> str:
    """'float' or 'double': the build's real type, from its manifest."""
    return json.loads((build_dir / "manifest.json").read_text())["real"]


def parse(output: str, real: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The driver's output as (status per recorded step, torques [steps x n], final positions)."""
    dtype, width = (np.float32, 8) if real == "float" else (np.float64, 16)
    utype = np.uint32 if real == "float" else np.uint64
    status, tau, q = [], [], None
    for line in output.splitlines():
        parts = line.split()
        if parts[0] == "q":
            q = np.array([int(h, 16) for h in parts[1:]], dtype=np.uint64).view(np.float64)
            continue
        status.append(int(parts[1]))
        assert all(len(h) == width for h in parts[2:]), line
        tau.append(np.array([int(h, 16) for h in parts[2:]], dtype=utype).view(dtype))
    assert q is not None and tau, f"incomplete driver output:\n{output[-2000:]}"
    return np.array(status), np.array(tau, dtype=float), q


def spec_variant(src: Path, out_dir: Path, name: str, real: str | None = None,
                 replace: tuple[tuple[str, str], ...] = ()) -> Path:
    """A copy of the spec `src` renamed `name`, with `real:` set and the (regex, replacement)
    pairs of `replace` applied: for builds into a tmp dir."""
    text = re.sub(r"^name: .*$", f"name: {name}", src.read_text(), flags=re.M)
    if real is not None:
        if re.search(r"^real: ", text, flags=re.M):
            text = re.sub(r"^real: .*$", f"real: {real}", text, flags=re.M)
        else:
            text = re.sub(r"^(sample_time: .*)$", rf"\1\nreal: {real}", text, count=1, flags=re.M)
    for pattern, repl in replace:
        text, count = re.subn(pattern, repl, text, flags=re.M)
        assert count, f"{pattern!r} not found in {src}"
    path = out_dir / f"{name}.yaml"
    path.write_text(text)
    return path
