"""Hostile input, safe output (issue 5): fuzz every generated step under ASan and UBSan.

tests/fuzz/fuzz_step.c is compiled against each build in generated/ with clang
`-fsanitize=address,undefined -fno-sanitize-recover=all` and strict C99 warnings, and runs
CALLS seeded random calls: inputs mixed per element from huge, tiny, denormal, zero, NaN, +-Inf,
random bits and ordinary values, with set_tracking_enabled (axes out of range too) and init
interleaved. The driver checks, per call: status 0 => finite torque within the spec's limit and
a finite state; status != 0 => zero torque and the state's bytes unchanged. The torque limits are
read here from the spec's YAML (independently of syncgen's loader) and passed on the command line.

SYNCGEN_FUZZ_SEED and SYNCGEN_FUZZ_CALLS override the seed (1) and the calls per build (200000).
Run with `pytest -s` to see the counts.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import zlib
from pathlib import Path

import pytest
import yaml

from conftest import ROOT, SPECS

FUZZ_DIR = ROOT / "tests" / "fuzz"
DRIVER = FUZZ_DIR / "fuzz_step.c"
SEED = int(os.environ.get("SYNCGEN_FUZZ_SEED", "1"))
CALLS = int(os.environ.get("SYNCGEN_FUZZ_CALLS", "200000"))
MIN_CALLS = 100_000
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wshadow", "-Wconversion",
         "-Wdouble-promotion", "-ffp-contract=off", "-fsanitize=address,undefined",
         "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g", "-O1"]
SANITIZER_WORDS = ("runtime error", "AddressSanitizer", "LeakSanitizer", "UndefinedBehaviorSanitizer")
ENV = {**os.environ, "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:halt_on_error=1",
       "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1"}
# the builds the issue names explicitly: double coupled control, float, torque limits
REQUIRED = {"paper4_coupled_control", "paper4_finite_time", "gantry2"}


def _spec(path: Path) -> dict:
    with open(path, encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def _builds() -> list[tuple[str, Path]]:
    out = []
    for path in SPECS:
        name = _spec(path)["name"]
        if (ROOT / "generated" / name / f"{name}.c").is_file():
            out.append((name, path))
    return out


BUILDS = _builds()


def _limits(spec: dict) -> list[str]:
    """Each axis's torque limit as the driver wants it: a number, or "inf" without one.
    float(): PyYAML reads 1e3 (no dot) as a string."""
    return [repr(float(ax["torque_limit"])) if ax.get("torque_limit") is not None else "inf"
            for ax in spec["axes"]]


def _clang() -> str:
    cc = shutil.which("clang")
    if cc is None:
        pytest.fail("clang is not installed (it and libclang-rt-dev are needed for the sanitizers)")
    return cc


def _domain(build_dir: Path, name: str) -> list[str]:
    """Task builds: -DFUZZ_Q_LO/HI, the domain of every axis (plausible positions are drawn in it)."""
    manifest = json.loads((build_dir / "manifest.json").read_text())
    if not manifest["mode"].startswith("task"):
        return []
    spec = _spec(ROOT / "specs" / manifest["spec"])
    bounds = [spec["task"].get("domain", {}).get(ax["name"], [-10.0, 10.0]) for ax in spec["axes"]]
    return [f"-DFUZZ_Q_LO={','.join(repr(float(b[0])) for b in bounds)}",
            f"-DFUZZ_Q_HI={','.join(repr(float(b[1])) for b in bounds)}"]


def compile_driver(build_dir: Path, name: str, exe: Path, controller: Path | None = None,
                   nan_probe: bool = False) -> None:
    supervised = f"#define {name.upper()}_FAULT 3" in (build_dir / f"{name}.h").read_text()
    cmd = [_clang(), *FLAGS, f"-I{build_dir}", f'-DHDR="{name}.h"', f"-DPFX={name}", f"-DUPFX={name.upper()}",
           *_domain(build_dir, name), *(["-DFUZZ_SUPERVISED"] if supervised else [])]
    if nan_probe:
        cmd += ["-DNAN_PROBE", "-include", str(FUZZ_DIR / "nan_probe.h")]
        # the emitter writes a saturation against a constant as a select, (x < c) ? x : c, which
        # maps NaN to c just as fmin does: route those through the probes too, in a copy
        source = (controller or build_dir / f"{name}.c").read_text()
        probed = re.sub(SELECT, lambda m: f"{'fmin' if m.group(2) == '<' else 'fmax'}{'f' if m.group(3).endswith('f') or m.group(3).endswith('f)') else ''}({m.group(1)}, {m.group(3)})", source)
        controller = exe.parent / f"{name}_probed.c"
        controller.write_text(probed)
    cmd += [str(DRIVER), str(controller or build_dir / f"{name}.c"), "-lm", "-o", str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and not proc.stderr.strip(), f"{' '.join(cmd)}\n{proc.stdout}{proc.stderr}"


def build_seed(name: str) -> int:
    """SEED mixed with the build's name: each build gets its own (repeatable) inputs."""
    return SEED * 1_000_003 + zlib.crc32(name.encode())


def run_driver(exe: Path, limits: list[str], calls: int = CALLS, seed: int = SEED):
    proc = subprocess.run([str(exe), str(seed), str(calls), *limits], capture_output=True, text=True,
                          timeout=600, env=ENV)
    summary = None
    for line in proc.stdout.splitlines():
        if line.startswith("{"):
            summary = json.loads(line)
    return proc, summary


def _sanitizer_report(text: str) -> bool:
    return any(w in text for w in SANITIZER_WORDS)


def test_the_issues_builds_are_covered():
    names = {name for name, _ in BUILDS}
    assert REQUIRED <= names, f"missing from generated/: {sorted(REQUIRED - names)}"
    reals = {_spec(path).get("real", "double") for _, path in BUILDS}
    assert {"float", "double"} <= reals
    assert any(ax.get("torque_limit") for _, path in BUILDS for ax in _spec(path)["axes"])


@pytest.mark.parametrize("name,spec_path", BUILDS, ids=[b[0] for b in BUILDS])
def test_fuzz_step(name, spec_path, tmp_path, figure):
    build_dir = ROOT / "generated" / name
    spec = _spec(spec_path)
    limits = _limits(spec)
    exe = tmp_path / f"fuzz_{name}"
    compile_driver(build_dir, name, exe)
    proc, summary = run_driver(exe, limits, seed=build_seed(name))
    closing = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""
    figure(f"\n[{name}] seed={build_seed(name)} limits={limits} {closing}\n[{name}] {json.dumps(summary)}")
    assert not _sanitizer_report(proc.stderr), proc.stderr[-6000:]
    assert proc.returncode == 0, (proc.stdout[-6000:] + proc.stderr[-3000:])
    assert summary is not None and summary["failed_calls"] == 0 and summary["failed_checks"] == 0
    assert re.fullmatch(rf"fuzz: {summary['calls']} passed, 0 failed", closing)
    assert summary["calls"] == CALLS >= MIN_CALLS
    assert summary["n_axes"] == len(spec["axes"])
    assert summary["real"] == spec.get("real", "double")
    # the run exercised both outcomes and the switches, not just one branch
    # (a supervised build trips on most plausible draws, whose errors reach 1e4: status 3, cleared at once)
    computed = summary["ok"] + summary["faults"]
    assert computed >= CALLS // 10 and summary["rejected"] >= CALLS // 10 and summary["ok"] >= CALLS // 200
    assert summary["ok"] + summary["rejected"] + summary["faults"] == summary["calls"]
    assert summary["set_tracking_calls"] >= CALLS // 50 and summary["out_of_range_axes"] > 0
    if any(v != "inf" for v in limits):
        assert summary["saturated_torques"] > 0, "no call reached the torque limit: the limit check is untested"


def test_fuzz_runs_repeat(tmp_path):
    """Seeded: the same seed gives the same counts, another seed other inputs."""
    exe = tmp_path / "fuzz"
    compile_driver(ROOT / "generated" / "gantry2", "gantry2", exe)
    runs = [run_driver(exe, ["800.0", "800.0"], calls=20000, seed=s)[1] for s in (7, 7, 8)]
    assert runs[0] == runs[1]
    assert runs[0]["drawn"] != runs[2]["drawn"]


# The fuzzer must bite: mutants of gantry2.c that break one promise each are caught. The patterns
# are loose on purpose (the generator's text changes); a pattern that stops matching fails loudly.
MUTANTS = {
    "saturation_too_wide": (r"\((\w+) < 800\.0\) \? \1 : 800\.0", r"(\1 < 900.0) ? \1 : 900.0",
                            "above the torque limit"),
    "no_finiteness_check": (r"#include <math\.h>",
                            "#include <math.h>\n#undef isfinite\n#define isfinite(x) ((void)(x), 1)",
                            r"status 0 (with a non-finite torque|left a non-finite number in the state)"),
    "rejected_torque_not_zero": (r"tau\[i\] = 0\.0;", "tau[i] = 1.0;", "rejected step with nonzero torque"),
    "rejected_state_written": (r"tau\[i\] = 0\.0;", "tau[i] = 0.0;\n            s->x[0] += 1.0;",
                               "rejected step changed the state"),
    "axis_range_off_by_one": (r"axis\s*(<|>=)\s*GANTRY2_N_AXES",
                              lambda m: m.group(0).replace(">=", ">") if ">=" in m.group(0)
                              else m.group(0).replace("<", "<="),
                              r"runtime error: index \d+ out of bounds|AddressSanitizer"),
}


@pytest.mark.parametrize("mutant", sorted(MUTANTS))
def test_fuzzer_catches_broken_controller(mutant, tmp_path, figure):
    pattern, replacement, expected = MUTANTS[mutant]
    src = ROOT / "generated" / "gantry2"
    text, count = re.subn(pattern, replacement, (src / "gantry2.c").read_text())
    assert count > 0, f"mutation {mutant} no longer applies to gantry2.c: update the pattern"
    mutated = tmp_path / "gantry2.c"
    mutated.write_text(text)
    exe = tmp_path / "fuzz"
    compile_driver(src, "gantry2", exe, controller=mutated)
    proc, _ = run_driver(exe, ["800.0", "800.0"], calls=50000)
    assert proc.returncode != 0
    found = re.search(expected, proc.stdout + proc.stderr)
    assert found, (proc.stdout[-3000:] + proc.stderr[-3000:])
    figure(f"\n[{mutant}] caught: {found.group(0)}")


# A NaN computed inside the step (0 * inf on an axis whose tracking is off, inf - inf) used to reach
# the saturation's fmin/fmax and come out as a finite full-scale torque with status 0 (gantry2: step
# once at rest, set_tracking_enabled(s, 0, 0), then q[0] = 1e303). The step now also checks the sum of
# the unsaturated torques and sigmas; the probe counts any NaN that still reaches a saturation unseen.
PROBE_CALLS = max(CALLS, 1_000_000)


# only the builds whose step calls fmin/fmax (torque limits, the sliding law's sat): elsewhere the
# probe has nothing to see
SELECT = r"\((\w+) ([<>]) (\(?-?[0-9][0-9.e+-]*f?\)?)\) \? \1 : \3(?=;)"
PROBED = [(n, p) for n, p in BUILDS
          if any(re.search(pattern, (ROOT / "generated" / n / f"{n}.c").read_text())
                 for pattern in (r"\bfm(in|ax)f?\(", SELECT))]


def test_the_probe_sees_the_saturating_builds():
    assert {"gantry2", "paper4_finite_time"} <= {n for n, _ in PROBED}


@pytest.mark.parametrize("name,spec_path", [pytest.param(n, p, id=n) for n, p in PROBED])
def test_no_nan_is_masked_by_saturation(name, spec_path, tmp_path, figure):
    build_dir = ROOT / "generated" / name
    limits = _limits(_spec(spec_path))
    exe = tmp_path / f"fuzz_probe_{name}"
    compile_driver(build_dir, name, exe, nan_probe=True)
    proc, summary = run_driver(exe, limits, calls=PROBE_CALLS, seed=build_seed(name))
    figure(f"\n[{name}] nan probe: masked_nan={summary and summary['masked_nan']} of {summary and summary['ok']} ok")
    assert not _sanitizer_report(proc.stderr), proc.stderr[-6000:]
    assert summary is not None and summary["nan_probe"] is True
    assert summary["masked_nan"] == 0, "\n".join(proc.stdout.splitlines()[:12])
    assert proc.returncode == 0
