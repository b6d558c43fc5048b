"""The generated C: warning-free C99 with gcc and clang, and the API's promises, run for real."""

import math

import numpy as np
import pytest

import syncgen
from syncgen.toolchain import ccontroller
from syncgen.toolchain import STRICT, compile_c

from conftest import ROOT, SPECS


@pytest.mark.parametrize("spec_path", SPECS, ids=lambda p: p.stem)
def test_controller_and_simulation_compile_without_warnings(spec_path, compiler, tmp_path):
    name = syncgen.load_spec(spec_path).name
    src = ROOT / "generated" / name
    for opt in ("-O0", "-O2"):
        compile_c([src / f"{name}_sim.c", src / f"{name}.c"], tmp_path / f"sim{opt}", cc=compiler,
                  flags=STRICT + (opt, "-Wshadow", "-Wconversion" if "float" in (src / f"{name}.h").read_text()
                                  else "-Wdouble-promotion", f"-I{src}"))


def test_controller_has_no_mutable_static_data_and_no_allocation():
    for spec_path in SPECS:
        name = syncgen.load_spec(spec_path).name
        text = (ROOT / "generated" / name / f"{name}.c").read_text()
        for word in ("malloc", "calloc", "free(", "realloc"):
            assert word not in text
        for line in text.splitlines():
            if line.startswith("static ") and "(" not in line:
                pytest.fail(f"{name}.c has file-scope static data: {line}")


@pytest.fixture(scope="module")
def paper_cc():
    return ccontroller.load(ROOT / "generated" / "paper4_coupled_control")


def _inputs(n, seed=0):
    rng = np.random.default_rng(seed)
    return [rng.normal(0, 1, n) for _ in range(4)]


def test_two_instances_do_not_interfere(paper_cc):
    a = ccontroller.load(ROOT / "generated" / "paper4_coupled_control")
    q, dq, ref, dref = _inputs(4)
    for _ in range(5):
        paper_cc.step(q, dq, ref, dref)
    outs = [a.step(q * 0.5, dq, ref, dref)[1] for _ in range(3)]
    b = ccontroller.load(ROOT / "generated" / "paper4_coupled_control")
    assert [list(b.step(q * 0.5, dq, ref, dref)[1]) for _ in range(3)] == [list(o) for o in outs]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("which", range(4))
def test_non_finite_input_gives_status_1_zero_torque_and_untouched_state(paper_cc, bad, which):
    paper_cc.init()
    args = _inputs(4, seed=which)
    for _ in range(20):
        assert paper_cc.step(*args)[0] == 0
    before = paper_cc.get_state()
    poisoned = [a.copy() for a in args]
    poisoned[which][2] = bad
    status, tau = paper_cc.step(*poisoned)
    assert status == 1 and np.all(tau == 0)
    after = paper_cc.get_state()
    for key in before:
        assert np.array_equal(before[key], after[key])


def test_result_that_overflows_is_rejected_too(paper_cc):
    paper_cc.init()
    status, tau = paper_cc.step(np.full(4, 1e307), np.zeros(4), np.full(4, -1e307), np.zeros(4))
    assert status == 1 and np.all(tau == 0)


def test_axis_out_of_range_is_ignored_and_switch_is_idempotent(paper_cc):
    paper_cc.init()
    before = paper_cc.get_state()
    for axis in (-1, 4, 1000):
        paper_cc.set_tracking_enabled(axis, False)
    assert all(np.array_equal(before[k], paper_cc.get_state()[k]) for k in before)
    paper_cc.set_tracking_enabled(2, False)
    paper_cc.set_tracking_enabled(2, False)
    assert list(paper_cc.get_state()["enabled"]) == [1, 1, 0, 1]


def test_torque_never_exceeds_the_limit():
    ctl = ccontroller.load(ROOT / "generated" / "gantry2")
    rng = np.random.default_rng(3)
    for _ in range(2000):
        status, tau = ctl.step(rng.normal(0, 5, 2), rng.normal(0, 50, 2), rng.normal(0, 5, 2), rng.normal(0, 5, 2))
        assert status == 0 and np.all(np.abs(tau) <= 800.0)


def test_disabled_axis_gets_only_disturbance_compensation():
    """Tracking mode: a disabled axis's torque is its DOB estimate alone (zero right after init)."""
    ctl = ccontroller.load(ROOT / "generated" / "paper4_tracking")
    ctl.set_tracking_enabled(1, False)
    status, tau = ctl.step(np.zeros(4), np.zeros(4), np.array([1.0, 2.0, 3.0, 4.0]), np.zeros(4))
    assert status == 0 and tau[1] == 0 and np.all(tau[[0, 2, 3]] != 0)


def test_reenabling_restarts_the_tracking_observer_without_a_bump():
    ctl = ccontroller.load(ROOT / "generated" / "paper4_tracking")
    d = syncgen.design(syncgen.load_spec(ROOT / "specs" / "paper4_tracking.yaml"))
    q, dq, ref, dref = np.zeros(4), np.zeros(4), np.full(4, 1e-3), np.zeros(4)
    for _ in range(10):
        ctl.step(q, dq, ref, dref)
    ctl.set_tracking_enabled(0, False)
    ctl.step(q, dq, ref, dref)
    ctl.set_tracking_enabled(0, True)
    state = ctl.get_state()
    tracking = next(b for b in d.blocks if b.name == "tracking")
    assert state["started"][tracking.offset] == 0 and state["started"][tracking.offset + 1] == 1


@pytest.mark.parametrize("spec_path", SPECS, ids=lambda p: p.stem)
def test_every_non_finite_input_element_gives_status_1(spec_path):
    """Status 1, zero torque, state untouched for NaN, +inf or -inf in any element of q, dq, ref or
    dref, in every example build. The step tests most inputs through chk (syncgen proves that each
    reaches it through operators that keep NaN and infinity), so this covers that proof too."""
    name = syncgen.load_spec(spec_path).name
    ctl = ccontroller.load(ROOT / "generated" / name)
    n = ctl.n
    d = syncgen.design(syncgen.load_spec(spec_path), emit_c=False)
    q0 = np.asarray(d.operating_point or np.zeros(n), float)
    h0 = np.asarray(d.h(q0), float).ravel()
    args = [q0, np.zeros(n), h0 + 1e-3, np.zeros(n)]
    ctl.init()
    for _ in range(3):
        assert ctl.step(*args)[0] == 0
    before = ctl.get_state()
    for which in range(4):
        for k in range(n):
            for bad in (math.nan, math.inf, -math.inf):
                poisoned = [a.copy() for a in args]
                poisoned[which][k] = bad
                status, tau = ctl.step(*poisoned)
                assert status == 1 and np.all(tau == 0), (which, k, bad, status)
                after = ctl.get_state()
                assert all(np.array_equal(before[key], after[key]) for key in before)
