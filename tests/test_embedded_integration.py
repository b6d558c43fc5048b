"""Drop-in integration: a foreign CMake project (add_subdirectory + syncgen::<name>) and a plain
Makefile (include <name>.mk) build against the generated folder, untouched, and compute exactly
what the controller loaded into Python with syncgen.load computes."""

import numpy as np
import pytest

import syncgen
from syncgen.toolchain import ccontroller
from syncgen.emit import codegen

from conftest import ROOT
from embedded import harness

NAME = "paper4_coupled_error"
BUILD = ROOT / "generated" / NAME
STEPS = 6

# A user's program: only the documented API. Prints status and torques (C99 %a: exact) per step.
MAIN_C = r"""#include <stdio.h>
#include "paper4_coupled_error.h"

int main(void)
{
    paper4_coupled_error_state s;
    paper4_coupled_error_real q[PAPER4_COUPLED_ERROR_N_AXES], dq[PAPER4_COUPLED_ERROR_N_AXES];
    paper4_coupled_error_real ref[PAPER4_COUPLED_ERROR_N_AXES], dref[PAPER4_COUPLED_ERROR_N_AXES];
    paper4_coupled_error_real tau[PAPER4_COUPLED_ERROR_N_AXES];
    int k, i;
    paper4_coupled_error_init(&s);
    for (k = 0; k < %(steps)d; k++) {
        if (k == 3) {
            paper4_coupled_error_set_tracking_enabled(&s, 1, 0);
        }
        for (i = 0; i < PAPER4_COUPLED_ERROR_N_AXES; i++) {
            q[i] = 0.001 * (k + 1) * (i + 1);
            dq[i] = 0.01 * (k - i);
            ref[i] = 0.5 * (i + 1);
            dref[i] = 0.0;
        }
        printf("%%d", paper4_coupled_error_step(&s, q, dq, ref, dref, tau));
        for (i = 0; i < PAPER4_COUPLED_ERROR_N_AXES; i++) {
            printf(" %%a", tau[i]);
        }
        printf("\n");
    }
    return 0;
}
""" % {"steps": STEPS}


def _expected() -> list[str]:
    """The same sequence through syncgen.load (the controller compiled for ctypes)."""
    ctl = syncgen.load(BUILD)
    lines = []
    for k in range(STEPS):
        if k == 3:
            ctl.set_tracking_enabled(1, False)
        i = np.arange(4)
        status, tau = ctl.step(0.001 * (k + 1) * (i + 1), 0.01 * (k - i), 0.5 * (i + 1), np.zeros(4))
        lines.append((status, [float(t) for t in tau]))
    return lines


def _parse(output: str):
    return [(int(p[0]), [float.fromhex(v) for v in p[1:]]) for p in (line.split() for line in output.splitlines())]


@pytest.fixture(scope="module")
def expected():
    return _expected()


def _untouched():
    assert sorted(p.name for p in BUILD.iterdir()) == sorted(codegen.render(syncgen.design(
        syncgen.load_spec(ROOT / "specs" / f"{NAME}.yaml"))))
    assert syncgen.check_build(syncgen.load_spec(ROOT / "specs" / f"{NAME}.yaml"), ROOT / "generated") == []


def test_syncgen_load_is_the_ctypes_loader_on_numpy_arrays(expected):
    assert syncgen.load is ccontroller.load
    ctl = syncgen.load(BUILD)
    assert (ctl.n, ctl.dtype) == (4, np.float64)
    status, tau = ctl.step(np.zeros(4), np.zeros(4), np.ones(4), np.zeros(4))
    assert status == 0 and isinstance(tau, np.ndarray) and tau.shape == (4,) and np.all(tau != 0)
    ctl.init()
    ctl.set_tracking_enabled(1, False)          # feedback off: right after init, zero torque on axis 1
    status, tau = ctl.step([0.0] * 4, [0.0] * 4, [1.0] * 4, [0.0] * 4)
    assert status == 0 and tau[1] == 0 and np.all(tau[[0, 2, 3]] != 0)


def test_a_foreign_cmake_project_uses_add_subdirectory_and_the_namespaced_target(tmp_path, expected):
    harness.need("cmake", "gcc")
    app = tmp_path / "app"
    app.mkdir()
    (app / "main.c").write_text(MAIN_C)
    (app / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.13)\n"
        "project(foreign_app C)\n"
        "set(CONTROLLER_DIR \"\" CACHE PATH \"a syncgen build folder\")\n"
        f"add_subdirectory(${{CONTROLLER_DIR}} {NAME})\n"
        "add_executable(app main.c)\n"
        f"target_link_libraries(app PRIVATE syncgen::{NAME})\n")
    harness.run(["cmake", "-S", app, "-B", tmp_path / "build", f"-DCONTROLLER_DIR={BUILD}",
                 "-DCMAKE_C_COMPILER=gcc", "-DCMAKE_C_FLAGS=-ffp-contract=off -Wall -Wextra -Werror"])
    harness.run(["cmake", "--build", tmp_path / "build"])
    assert _parse(harness.run([tmp_path / "build" / "app"]).stdout) == expected
    _untouched()


def test_a_plain_makefile_includes_the_fragment(tmp_path, expected):
    harness.need("make", "gcc")
    upper = NAME.upper()
    (tmp_path / "main.c").write_text(MAIN_C)
    (tmp_path / "Makefile").write_text(
        f"include {BUILD}/{NAME}.mk\n"
        "CC = gcc\n"
        "CFLAGS = -O2 -ffp-contract=off -Wall -Wextra -Wpedantic -Werror\n"
        "all: app sim\n"
        f"app: main.c $({upper}_SRCS)\n"
        f"\t$(CC) $(CFLAGS) $({upper}_CFLAGS) $({upper}_INCLUDES) -o $@ $^ $({upper}_LDLIBS)\n"
        f"sim: $({upper}_SIM_SRCS) $({upper}_SRCS)\n"
        f"\t$(CC) $(CFLAGS) $({upper}_CFLAGS) $({upper}_INCLUDES) -o $@ $^ $({upper}_LDLIBS)\n"
        "print:\n"
        f"\t@echo $({upper}_DIR)\n")
    harness.run(["make", "-C", tmp_path, "all"])
    assert _parse(harness.run([tmp_path / "app"]).stdout) == expected
    assert (tmp_path / "sim").is_file()
    assert harness.run(["make", "-s", "--no-print-directory", "-C", tmp_path, "print"]).stdout.strip() == str(BUILD)
    _untouched()
