"""What the generated files promise their user: identity from the spec's meaning (a comment changes
no byte, a gain does), the make fragment's flags on the generated source only, the sample period
in forms that force no floating type, a .c that refuses -ffast-math, and the units of each axis and
task coordinate in the header's documentation."""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
from fractions import Fraction
from pathlib import Path

import pytest

import syncgen
from syncgen.emit import codegen
from syncgen.spec.model import TaskCoordinate

from conftest import ROOT

GANTRY = ROOT / "specs" / "gantry2.yaml"
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]
CONTROLLER_FILES = ("gantry2.h", "gantry2.c", "gantry2_sim.c", "gantry2.mk", "CMakeLists.txt")


def render_text(path: Path) -> dict[str, bytes]:
    return codegen.render(syncgen.design(syncgen.load_spec(path)))


def write_build(files: dict[str, bytes], folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (folder / name).write_bytes(data)
    return folder


# --- 4: identity from the meaning ---------------------------------------------------------------

SAME_MEANING = {
    "comment": lambda t: "# reviewed 2026-12-16 by QA\n" + t.replace("# 10 kHz", "# ten kilohertz"),
    "layout": lambda t: t.replace("  - {name: left, motion: linear, inertia: 12.0, torque_limit: 800}    # kg (moving mass share), N",
                                  "  - name: left\n    motion: linear\n    inertia: 12\n    torque_limit: 800.0"),
    "number_spelling": lambda t: t.replace("sample_time: 1.0e-4", "sample_time: 0.0001"),
    "description": lambda t: t.replace("A gantry: two linear motors", "A gantry, two linear motors"),
}


@pytest.fixture(scope="module")
def gantry_files():
    return render_text(GANTRY)


@pytest.mark.parametrize("edit", sorted(SAME_MEANING))
def test_an_edit_that_keeps_the_meaning_changes_no_generated_byte(edit, tmp_path, gantry_files):
    text = GANTRY.read_text()
    edited = SAME_MEANING[edit](text)
    assert edited != text, "gantry2.yaml changed: update this test's edit"
    spec = tmp_path / "renamed_elsewhere.yaml"
    spec.write_text(edited)
    files = render_text(spec)
    for name in CONTROLLER_FILES:
        assert files[name] == gantry_files[name], f"{edit} changed {name}"
    old, new = json.loads(gantry_files["manifest.json"]), json.loads(files["manifest.json"])
    assert new["spec_sha256"] != old["spec_sha256"]                 # provenance: the file's bytes
    assert new["spec_meaning_sha256"] == old["spec_meaning_sha256"]
    assert new["generation"] == old["generation"]


def test_a_changed_gain_changes_the_generation_of_h_and_c(tmp_path, gantry_files):
    spec = tmp_path / "gantry2.yaml"
    spec.write_text(GANTRY.read_text().replace("law: {type: linear, K: 15}", "law: {type: linear, K: 15.5}"))
    files = render_text(spec)
    gen = lambda f: re.search(rb"GANTRY2_GENERATION (0x[0-9a-f]+UL)", f["gantry2.h"]).group(1)
    assert gen(files) != gen(gantry_files)
    for name in ("gantry2.h", "gantry2.c"):
        assert files[name] != gantry_files[name]
    sha = lambda f: re.search(rb'GANTRY2_SPEC_SHA256 "([0-9a-f]{64})"', f["gantry2.h"]).group(1)
    assert sha(files) != sha(gantry_files)
    assert sha(gantry_files).decode() == json.loads(gantry_files["manifest.json"])["spec_meaning_sha256"]


# --- 5: the make fragment scopes -std=c99 to the generated source ---------------------------------

USER_MAIN = r'''#include <math.h>
#include <stdio.h>
#include "gantry2.h"
int main(void)
{
    static gantry2_state s;
    const double q[2] = {0.0, 0.0}, ref[2] = {M_PI / 8.0, M_PI / 8.0}, z[2] = {0.0, 0.0};
    double tau[2];
    gantry2_init(&s);
    printf("%d %.3f\n", gantry2_step(&s, q, z, ref, z, tau), M_PI);
    return 0;
}
'''


@pytest.mark.parametrize("user_flags", ["-O2 -Wall -Werror", "-std=gnu11 -O1 -Wall -Werror"])
def test_the_make_fragment_leaves_the_users_sources_their_own_flags(tmp_path, gantry_files, user_flags):
    """main.c uses M_PI, which -std=c99 hides; the fragment must compile only gantry2.c as C99."""
    build = write_build(gantry_files, tmp_path / "gen" / "gantry2")
    app = tmp_path / "app"
    app.mkdir()
    (app / "main.c").write_text(USER_MAIN)
    (app / "Makefile").write_text(
        f"include {build}/gantry2.mk\n"                 # at the top: it must not become the default goal
        f"CFLAGS = {user_flags}\n"
        "CPPFLAGS = $(GANTRY2_INCLUDES)\n"
        "app: main.o $(GANTRY2_OBJS)\n"
        "\t$(CC) $(LDFLAGS) -o $@ $^ $(GANTRY2_LDLIBS)\n"
        "clean:\n\trm -f app main.o\n")
    r = subprocess.run(["make", "-C", str(app)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    lines = [ln for ln in r.stdout.splitlines() if " -c " in ln or ln.startswith(("cc ", "gcc "))]
    c99 = [ln for ln in lines if "-std=c99" in ln]
    assert len(c99) == 1 and "gantry2.c" in c99[0], lines
    assert subprocess.run([app / "app"], capture_output=True, text=True).stdout.split()[1] == "3.142"
    assert sorted(p.name for p in build.iterdir()) == sorted(gantry_files)     # no object in the build folder


def test_the_make_fragment_keeps_the_old_variables(gantry_files, tmp_path):
    build = write_build(gantry_files, tmp_path / "g")
    mk = (build / "gantry2.mk").read_text()
    for var in ("SRCS", "INCLUDES", "CFLAGS", "LDLIBS", "SIM_SRCS", "DIR", "OBJS"):
        assert re.search(rf"^GANTRY2_{var} [:?]?=", mk, flags=re.M), var


# --- 6: the sample period without a floating type ------------------------------------------------

PERIOD_USER = r'''#include <stdint.h>
#include "{name}.h"
double period_d(void) {{ return (double){U}_SAMPLE_TIME_NUM / (double){U}_SAMPLE_TIME_DEN; }}
float period_f(void) {{ return (float){U}_SAMPLE_TIME_NUM / (float){U}_SAMPLE_TIME_DEN; }}
double period_ns_d(void) {{ return (double){U}_SAMPLE_TIME_NS * 1e-9; }}
float period_ns_f(void) {{ return (float){U}_SAMPLE_TIME_NS * 1e-9f; }}
uint32_t period_ns(void) {{ const uint32_t ns = {U}_SAMPLE_TIME_NS; return ns; }}
unsigned long rate_hz(void) {{ return {U}_SAMPLE_TIME_DEN / {U}_SAMPLE_TIME_NUM; }}
uint32_t timer_ticks(uint32_t clock_hz)
{{
    return (uint32_t)(((uint64_t)clock_hz * {U}_SAMPLE_TIME_NUM) / {U}_SAMPLE_TIME_DEN);
}}
{name}_real period_real(void) {{ return {U}_SAMPLE_TIME; }}
'''


@pytest.mark.parametrize("spec_name", ["gantry2", "paper4_finite_time"])   # double, float
@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_the_period_compiles_under_double_promotion_and_conversion_warnings(spec_name, cc, tmp_path):
    spec = syncgen.load_spec(ROOT / "specs" / f"{spec_name}.yaml")
    build = write_build(codegen.render(syncgen.design(spec)), tmp_path / spec_name)
    user = tmp_path / "user.c"
    user.write_text(PERIOD_USER.format(name=spec_name, U=spec_name.upper()))
    r = subprocess.run([cc, *STRICT, "-Wdouble-promotion", "-Wconversion", "-Wsign-conversion", f"-I{build}",
                        "-c", str(user), "-o", str(tmp_path / "user.o")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    header = (build / f"{spec_name}.h").read_text()
    num, den, ns = (int(re.search(rf"{spec_name.upper()}_SAMPLE_TIME_{k} (\d+)UL", header).group(1))
                    for k in ("NUM", "DEN", "NS"))
    assert float(Fraction(num, den)) == spec.sample_time and ns == round(spec.sample_time * 1e9)


@pytest.mark.parametrize("ts, num, den, ns, exact", [
    (28.5e-6, 57, 2000000, 28500, True), (1 / 35000, 1, 35000, 28571, False), (1.0e-4, 1, 10000, 100000, True),
    (0.00025, 1, 4000, 250000, True), (1.0, 1, 1, 10 ** 9, True), (1 / 3, 1, 3, 333333333, False),
    (1.2345678901e-5, 6173, 500000000, 12346, False)])
def test_period_fraction_and_nanoseconds(ts, num, den, ns, exact):
    """NUM/DEN rounds to the sample time when a denominator below 2^32 allows (else the nearest ns);
    NS is exact or the nearest whole ns."""
    from syncgen.emit.docs import period
    p = period(ts)
    assert p["den"] < 2 ** 32 and 0 < p["num"] <= p["den"]
    assert (float(Fraction(p["num"], p["den"])) == ts) is p["exact"]
    assert abs(Fraction(p["num"], p["den"]) - Fraction(ts)) <= Fraction(1, 2 * 10 ** 9)
    assert (p["num"], p["den"]) == (num, den)
    assert p["ns"] == ns and p["ns_exact"] is exact
    assert ("exactly" in p["ns_doc"]) is exact


# --- 7: -ffast-math refused ----------------------------------------------------------------------

@pytest.mark.parametrize("cc, flag", [("gcc", "-ffast-math"), ("clang", "-ffast-math"), ("gcc", "-ffinite-math-only"),
                                      ("clang", "-ffinite-math-only"), ("gcc", "-Ofast")])
def test_the_controller_refuses_to_compile_with_fast_math(cc, flag, tmp_path, gantry_files):
    build = write_build(gantry_files, tmp_path / "g")
    r = subprocess.run([cc, *STRICT, flag, "-c", str(build / "gantry2.c"), "-o", str(tmp_path / "g.o")],
                       capture_output=True, text=True)
    assert r.returncode != 0
    assert "#error" in r.stderr or "error:" in r.stderr
    assert "isfinite" in r.stderr and ("-ffast-math" in r.stderr or "-ffinite-math-only" in r.stderr), r.stderr


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_without_fast_math_it_compiles_clean(cc, tmp_path, gantry_files):
    build = write_build(gantry_files, tmp_path / "g")
    for extra in ([], ["-O3"], ["-fno-fast-math"]):
        r = subprocess.run([cc, *STRICT, *extra, "-c", str(build / "gantry2.c"), "-o", str(tmp_path / "g.o")],
                           capture_output=True, text=True)
        assert r.returncode == 0 and r.stderr == "", r.stderr


# --- 8: units of each axis and of the task coordinates -------------------------------------------

def _header(spec) -> str:
    return codegen.render(syncgen.design(spec))[f"{spec.name}.h"].decode()


def test_linear_axes_are_documented_in_m_and_n():
    spec = syncgen.load_spec(GANTRY)
    spec = dataclasses.replace(spec, axes=tuple(dataclasses.replace(ax, motion="linear") for ax in spec.axes))
    header = _header(spec)
    assert "positions m, velocities m/s, forces N" in header
    assert "force command tau (N)" in header
    assert "rad" not in header and "N m" not in header and "torques" not in header


def test_rotary_axes_are_documented_in_rad_and_n_m():
    header = _header(syncgen.load_spec(ROOT / "specs" / "paper4_coupled_error.yaml"))
    assert "positions rad, velocities rad/s, torques N m" in header and "torque command tau (N m)" in header


def test_mixed_axes_are_documented_per_axis():
    spec = syncgen.load_spec(GANTRY)
    spec = dataclasses.replace(spec, axes=(dataclasses.replace(spec.axes[0], motion="linear"),
                                           dataclasses.replace(spec.axes[1], motion="rotary")))
    header = _header(spec)
    assert "left (linear): m, m/s, N" in header and "right (rotary): rad, rad/s, N m" in header


def test_task_modes_name_the_task_coordinates():
    spec = syncgen.load_spec(ROOT / "specs" / "arm2_circle.yaml")
    header = _header(dataclasses.replace(spec, task=dataclasses.replace(spec.task, coordinates=())))
    assert re.search(r"task coordinates\s+h1, h2", header)
    coords = (TaskCoordinate("x", "m"), TaskCoordinate("y", "m"))
    header = _header(dataclasses.replace(spec, task=dataclasses.replace(spec.task, coordinates=coords)))
    assert re.search(r"task coordinates\s+x \[m\], y \[m\]", header)
    assert "q1 in [-1.5, 1.5] rad" in header       # the domain in the axis's own unit
