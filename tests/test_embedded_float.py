"""`real: float` done right: f-suffixed literals, float math functions, nothing promoted to double
(on the host and in the Cortex-M4F object), integers that fit a 32-bit MCU; and the error q - ref
formed first, so that a float controller at |q| ~ 1000 rad stays within one encoder count of the
double one along a closed-loop trajectory."""

import re

import numpy as np
import pytest

import syncgen
from syncgen.toolchain import target

from conftest import ROOT, SPECS
from embedded import harness

# float variants of these committed specs (every mode and law) are built into a tmp dir
VARIANTS = ["paper4_coupled_error", "paper4_coupled_control", "paper4_sync", "paper4_sliding", "machine3",
            "gantry2_supervised"]
MATH = ("exp", "log", "sqrt", "sin", "cos", "tan", "asin", "acos", "atan", "floor", "ceil", "fabs", "erf",
        "sinh", "cosh", "tanh", "log1p", "expm1", "pow", "fmod", "fmin", "fmax", "atan2", "copysign", "hypot")
ENCODER_COUNT = 1.0 / 14016.0        # rad: one count of the paper's rig's encoder (7.1e-5 rad)


@pytest.fixture(scope="module")
def float_builds(tmp_path_factory):
    """(folder, name) of float controllers: the committed float spec and float variants of others."""
    tmp = tmp_path_factory.mktemp("float")
    out = [(ROOT / "generated" / "paper4_finite_time", "paper4_finite_time")]
    for base in VARIANTS:
        spec = harness.spec_variant(ROOT / "specs" / f"{base}.yaml", tmp, f"f_{base}", real="float")
        out.append((syncgen.build(syncgen.load_spec(spec), tmp / "out"), f"f_{base}"))
    return out


def _code(text: str) -> str:
    """C text without comments and string literals."""
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    return re.sub(r'"(\\.|[^"\\])*"', '""', text)


def test_every_literal_is_float_and_every_math_function_the_float_one(float_builds):
    for build_dir, name in float_builds:
        for path in (build_dir / f"{name}.c", build_dir / f"{name}.h"):
            code = _code(path.read_text())
            reals = re.findall(r"(?<![\w.])((?:\d+\.\d*|\.\d+)(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)([fFlL]?)", code)
            assert reals, path
            assert [r for r, suffix in reals if suffix != "f"] == [], f"{path.name}: literals without f"
            calls = re.findall(r"\b(" + "|".join(MATH) + r")\s*\(", code)
            assert calls == [], f"{path.name}: double math functions {sorted(set(calls))}"


def test_nothing_is_promoted_to_double_on_the_host_or_the_cortex_m4f(float_builds, tmp_path):
    """-Wdouble-promotion (and -Wconversion) clean with gcc, clang and arm-none-eabi-gcc, and no
    double-precision run-time helper (__aeabi_d*, __aeabi_f2d) in the ARM object: an explicit
    (double) cast would slip past the warning, not past nm."""
    harness.need("gcc", "clang", "arm-none-eabi-gcc", "arm-none-eabi-nm")
    warn = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wdouble-promotion",
            "-Wfloat-conversion", "-Wconversion"]
    for build_dir, name in float_builds:
        src = build_dir / f"{name}.c"
        for cc, flags in (("gcc", []), ("clang", []), ("arm-none-eabi-gcc", harness.ARM_FLAGS)):
            harness.run([cc, *flags, *warn, f"-I{build_dir}", "-c", src, "-o", tmp_path / f"{name}-{cc}.o"])
        undefined = harness.run(["arm-none-eabi-nm", "-u", tmp_path / f"{name}-arm-none-eabi-gcc.o"]).stdout
        assert not re.search(r"__aeabi_d|__aeabi_f2d", undefined), f"{name}: soft double in\n{undefined}"
        assert target.measure(build_dir).soft_double == ()


def test_integer_types_fit_a_32_bit_mcu(float_builds):
    committed = [(ROOT / "generated" / p.stem, p.stem) for p in SPECS]
    for build_dir, name in committed + float_builds:
        for path in (build_dir / f"{name}.c", build_dir / f"{name}.h"):
            code = _code(path.read_text())
            for word in ("long long", "size_t", "ptrdiff_t", "intmax"):
                assert word not in code, f"{path.name}: {word}"
            # one 64-bit integer is allowed: the travel count of a sensors build (two-word adds on a
            # 32-bit core; a 32-bit count would overflow after 2^31 counts, 24000 motor turns on the rig)
            for line in code.splitlines():
                assert "int64" not in line or "travel" in line, f"{path.name}: {line.strip()}"
            assert not re.search(r"\b\d+[uU]?(LL|ll)\b", code)
            for value in re.findall(r"\b(0x[0-9a-fA-F]+)[uU]?[lL]*\b", code):
                assert int(value, 16) < 2 ** 32, f"{path.name}: {value} needs more than 32 bits"


def test_the_error_q_minus_ref_is_formed_first_and_q_enters_nowhere_else():
    """The documented numerical choice: q is used only in q[i] - ref[i], and that difference is the first
    thing the law does with q (the implicit sliding law forms dq - dref before it: velocities are no
    Sterbenz case). (Configuration-space modes: in the task modes q enters h(q), and the error is h(q) - ref.)"""
    for spec_path in SPECS:
        spec = syncgen.load_spec(spec_path)
        if spec.task is not None:
            continue
        name = spec.name
        text = (ROOT / "generated" / name / f"{name}.c").read_text()
        body = text[text.index(f"static void {name}__law("):]
        body = body[body.index("{"):body.index("\n}\n")]
        first = next(line for line in body.splitlines() if "=" in line and re.search(r"(?<![\w])q\[", line))
        # straight-line code reads q[0], q[1], ...; the loops of many axes (loops.py) q[k]
        assert re.search(r"= q\[(0|k)\] - ref\[\1\];$", first), f"{name}: q first enters the law in {first.strip()}"
        uses = re.findall(r"(?<![\w])q\[(\d+|k)\][^;]*", body)
        assert uses and all(re.search(rf"(?<!\w)q\[{k}\] - ref\[{k}\];", body) for k in uses)
        assert (len(re.findall(r"(?<![\w])q\[(?:\d+|k)\]", body))
                == len(re.findall(r"(?<![\w])q\[(\d+|k)\] - ref\[\1\]", body)))
        assert "Sterbenz" in text and "formed first" in text


def _closed_loop(ctl, offset: float, seconds: float = 0.4):
    """The paper's rig (inertia 1.2/0.85/1.3/0.9 x nominal, viscous and smooth Coulomb friction, a
    load), simulated in double in Python, tracking offset + 0.5 sin(2 pi 2 t) rad (+ 0.01 k per
    axis). Returns the position errors q - ref and the torques, step by step."""
    ts, n = 28.5e-6, 4
    inertia = 1e-3 * np.array([1.2, 0.85, 1.3, 0.9])
    load = np.array([0.01, 0.0, -0.01, 0.0])
    q, w = np.full(n, offset), np.zeros(n)
    errors, torques = [], []
    ctl.init()
    for k in range(int(round(seconds / ts))):
        t = k * ts
        ref = offset + 0.5 * np.sin(4 * np.pi * t) + 0.01 * np.arange(n)
        dref = np.full(n, 0.5 * 4 * np.pi * np.cos(4 * np.pi * t))
        status, tau = ctl.step(q, w, ref, dref)
        assert status == 0
        tau = tau.astype(float)
        w = w + ts * (tau - 2e-3 * w - 0.02 * np.tanh(w / 0.01) - load) / inertia
        q = q + ts * w
        errors.append(q - ref)
        torques.append(tau)
    return np.array(errors), np.array(torques)


@pytest.fixture(scope="module")
def float_and_double(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fd")
    out = {}
    for real in ("float", "double"):
        spec = harness.spec_variant(ROOT / "specs" / "paper4_coupled_error.yaml", tmp, f"fd_{real}", real=real)
        out[real] = syncgen.load(syncgen.build(syncgen.load_spec(spec), tmp / "out"))
    assert out["float"].dtype == np.float32 and out["double"].dtype == np.float64
    return out


def test_float_build_stays_within_one_encoder_count_of_double_at_1000_rad(float_and_double):
    """Tolerances: positions within one encoder count (1/14016 rad = 7.1e-5 rad; measured 2.7e-5,
    0.37 count); torques within 0.1 N m, twice what one float spacing of q at 1000 rad (6.1e-5 rad)
    makes through the observer's gain L C a = 2500 x 330 x 1e-3 = 825 N m/rad (measured 0.054 N m,
    rms 0.016, of a 1.9 N m peak). At q ~ 0 the same two builds agree to 1e-6 rad: the difference
    at 1000 rad is the rounding of q and ref themselves, nothing the law adds."""
    e_f, tau_f = _closed_loop(float_and_double["float"], 1000.0)
    e_d, tau_d = _closed_loop(float_and_double["double"], 1000.0)
    assert np.max(np.abs(e_f - e_d)) < ENCODER_COUNT
    assert np.max(np.abs(tau_f - tau_d)) < 0.1
    assert np.sqrt(np.mean((tau_f - tau_d) ** 2)) < 0.03
    assert np.max(np.abs(e_d[-3000:])) < 0.05          # and it is tracking (the sine is 0.5 rad)
    e_f0, _ = _closed_loop(float_and_double["float"], 0.0, seconds=0.1)
    e_d0, _ = _closed_loop(float_and_double["double"], 0.0, seconds=0.1)
    assert np.max(np.abs(e_f0 - e_d0)) < 1e-6
