"""The validation simulation (controller + plant) under valgrind memcheck: no invalid access, no
use of uninitialized memory, no leak (issue 5).

Each build's `<name>_sim.c` and `<name>.c` are compiled with -O1 -g and run under
`valgrind --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=all`; the trace written
under valgrind must also be byte-identical to the native one (uninitialized memory would show as
a difference). SYNCGEN_VALGRIND_ALL=1 runs every build in generated/ (about 35 s) instead of the
three below (double coupled control, torque limits, float).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import time

import pytest

from conftest import ROOT

DEFAULT = ["gantry2", "paper4_coupled_control", "paper4_finite_time"]
ALL = sorted(p.name for p in (ROOT / "generated").iterdir() if (p / f"{p.name}_sim.c").is_file())
BUILDS = ALL if os.environ.get("SYNCGEN_VALGRIND_ALL") else DEFAULT
VALGRIND = ["valgrind", "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=all",
            "--track-origins=yes"]


def _tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        pytest.fail(f"{name} is not installed")
    return path


@pytest.mark.parametrize("name", BUILDS)
def test_simulation_is_clean_under_valgrind(name, tmp_path, figure):
    src = ROOT / "generated" / name
    exe = tmp_path / f"{name}_sim"
    cmd = [_tool("gcc"), "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O1", "-g", f"-I{src}",
           str(src / f"{name}_sim.c"), str(src / f"{name}.c"), "-o", str(exe), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and not proc.stderr.strip(), proc.stderr

    t0 = time.monotonic()
    native = subprocess.run([str(exe), str(tmp_path / "native.csv")], capture_output=True, text=True, timeout=120)
    t_native = time.monotonic() - t0
    assert native.returncode == 0, native.stderr

    _tool("valgrind")
    t0 = time.monotonic()
    proc = subprocess.run([*VALGRIND, str(exe), str(tmp_path / "valgrind.csv")], capture_output=True, text=True,
                          timeout=600)
    t_valgrind = time.monotonic() - t0
    summary = next((line for line in proc.stderr.splitlines() if "ERROR SUMMARY" in line), "")
    figure(f"\n[{name}] native {t_native:.2f} s, valgrind {t_valgrind:.2f} s: {summary.split('== ', 1)[-1]}")
    assert proc.returncode == 0, proc.stderr[-6000:]
    assert re.search(r"ERROR SUMMARY: 0 errors from 0 contexts", proc.stderr), proc.stderr[-6000:]
    assert "All heap blocks were freed" in proc.stderr or "definitely lost: 0 bytes" in proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["finite"] is True and result["rejected_steps"] == 0
    assert (tmp_path / "valgrind.csv").read_bytes() == (tmp_path / "native.csv").read_bytes()
