"""The task modes: h(q) by the safe expression language, J by AD, regularity on the domain, the
law in task space, status 2 outside the domain, and an independent client on an arm."""

import json
import shutil
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

import syncgen
from syncgen.toolchain import ccontroller

from conftest import ROOT

ARM = ROOT / "specs" / "arm2_circle.yaml"


def _h_J(design):
    n = design.spec.n
    q, dq = ca.SX.sym("q", n), ca.SX.sym("dq", n)
    h = design.h(q)
    J = ca.jacobian(h, q)
    return (ca.Function("h", [q], [h]), ca.Function("J", [q], [J]),
            ca.Function("Jdq", [q, dq], [ca.jacobian(J @ dq, q) @ dq]))


@pytest.mark.parametrize("name", ["arm2_circle", "dual_arm_sync", "gantry2_task"])
def test_jacobian_and_its_rate_equal_finite_differences(name):
    d = syncgen.design(syncgen.load_spec(ROOT / "specs" / f"{name}.yaml"))
    h, J, Jdq = _h_J(d)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = np.array([rng.uniform(lo, hi) if np.isfinite(lo) else rng.normal() for lo, hi in d.spec.task.domain])
        dq = rng.normal(0, 1, d.spec.n)
        eps = 1e-6
        fd = np.column_stack([(np.array(h(q + eps * e)) - np.array(h(q - eps * e))).ravel() / (2 * eps)
                              for e in np.eye(d.spec.n)])
        assert np.allclose(np.array(J(q)), fd, atol=1e-8)
        fd_rate = (np.array(J(q + eps * dq)) - np.array(J(q - eps * dq))) / (2 * eps) @ dq
        assert np.allclose(np.array(Jdq(q, dq)).ravel(), fd_rate, atol=1e-7)


def test_arm_jacobian_is_the_textbook_one():
    d = syncgen.design(syncgen.load_spec(ARM))
    _, J, _ = _h_J(d)
    q1, q2 = 0.4, 1.1
    l1, l2 = 0.3, 0.25
    textbook = [[-l1 * np.sin(q1) - l2 * np.sin(q1 + q2), -l2 * np.sin(q1 + q2)],
                [l1 * np.cos(q1) + l2 * np.cos(q1 + q2), l2 * np.cos(q1 + q2)]]
    assert np.allclose(np.array(J([q1, q2])), textbook, rtol=1e-14)


@pytest.mark.parametrize("name", ["arm2_circle", "dual_arm_sync", "gantry2_task"])
def test_task_space_tracking_converges_in_the_compiled_simulation(name):
    r = syncgen.simulate(syncgen.load_spec(ROOT / "specs" / f"{name}.yaml"))
    late = r.trace.t > r.trace.t[-1] - 1.0
    assert np.max(np.abs(r.trace.e[late])) < 1e-5
    assert r.summary["rejected_steps"] == 0
    # the errors are task errors: h(q) - h_ref, not q - ref
    assert not np.allclose(r.trace.e, r.trace.q - r.trace.ref)


def test_dual_arm_task_synchronization_holds_the_arms_together():
    """The difference of the two end effectors (what would strain a carried object) is the
    stiffly controlled coordinate: it converges faster than the common motion."""
    r = syncgen.simulate(syncgen.load_spec(ROOT / "specs" / "dual_arm_sync.yaml"))
    t, e = r.trace.t, r.trace.e
    diff = np.hypot(e[:, 0] - e[:, 2], e[:, 1] - e[:, 3])
    mean = np.hypot(e[:, 0] + e[:, 2], e[:, 1] + e[:, 3]) / 2
    k = np.searchsorted(t, 0.1)
    assert diff[k] / diff[0] < 0.3 * (mean[k] / mean[0])


def test_domain_crossing_a_singularity_is_rejected_naming_the_point():
    text = ARM.read_text().replace("q2: [0.2, 2.8]", "q2: [-0.5, 2.8]")
    with pytest.raises(syncgen.SpecError) as err:
        syncgen.design(syncgen.loads_spec(text, source="arm.yaml"))
    assert err.value.path == "task.domain" and "singular" in err.value.message
    # the point it names is next to a real singularity: det J = l1 l2 sin(q2) = 0 at q2 = 0
    q2 = float(err.value.message.split("q2 = ")[1].split(";")[0].split(" ")[0].rstrip(","))
    assert abs(q2) < 0.05


def test_domain_touching_a_singular_grid_point_is_rejected():
    text = ARM.read_text().replace("q2: [0.2, 2.8]", "q2: [0.0, 2.8]")
    with pytest.raises(syncgen.SpecError, match=r"singular in the domain at .*q2 = 0\b"):
        syncgen.design(syncgen.loads_spec(text))


def test_step_returns_status_2_outside_the_domain_with_zero_torque_and_untouched_state():
    ctl = ccontroller.load(ROOT / "generated" / "arm2_circle")
    q, ref = np.array([0.2, 1.4]), np.array([0.36, 0.24])
    for _ in range(10):
        assert ctl.step(q, np.zeros(2), ref, np.zeros(2))[0] == 0
    before = ctl.get_state()
    # past q2 >= 0.2, q1 <= 1.5, q2 <= 2.8; at q2 = 0 (and 1e-300) J is singular, so the law's results
    # are not finite there: still status 2, a finite q outside the domain, not status 1
    for bad_q in ([0.2, 0.1], [0.2, -1.0], [2.0, 1.4], [0.2, 3.0], [0.2, 0.0], [0.2, 1e-300]):
        status, tau = ctl.step(np.array(bad_q), np.zeros(2), ref, np.zeros(2))
        assert status == 2 and np.all(tau == 0)
        after = ctl.get_state()
        assert all(np.array_equal(before[k], after[k]) for k in before)
    assert ctl.step(q, np.zeros(2), ref, np.zeros(2))[0] == 0          # and it resumes inside


def test_independent_client_tracks_the_end_effector_circle(tmp_path, compiler, figure):
    spec = ROOT / "tests" / "client" / "specs" / "client_arm.yaml"
    r = subprocess.run([sys.executable, "-m", "syncgen.cli", "build", str(spec), "-o", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "client_arm"
    exe = tmp_path / "task_client"
    subprocess.run([shutil.which(compiler), "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2",
                    f"-I{out}", '-DHDR="client_arm.h"', "-DPFX=client_arm", "-DUPFX=CLIENT_ARM",
                    str(ROOT / "tests" / "client" / "task_client.c"), str(out / "client_arm.c"), "-lm", "-o", str(exe)],
                   check=True)
    run = subprocess.run([str(exe), "4.0", "2.0", "1e-4"], capture_output=True, text=True, timeout=60)
    figures = json.loads(run.stdout)
    figure(f"\n[{compiler}] end-effector circle: {figures}")
    assert figures["failures"] == 0
    assert figures["worst_task_error"] < 1e-4            # m, after the 2 s transient
    assert run.returncode == 0


def test_task_plots_show_task_coordinates(tmp_path):
    from syncgen.check.plots import plot_all
    spec = syncgen.load_spec(ARM)
    paths = plot_all(spec, syncgen.simulate(spec), tmp_path)
    assert [p.name for p in paths] == ["arm2_circle_errors.png", "arm2_circle_torques.png", "arm2_circle_sync.png",
                                       "arm2_circle_positions.png"]
    assert all(p.read_bytes().startswith(b"\x89PNG") and p.stat().st_size > 10_000 for p in paths)


def test_constant_det_is_proved_symbolically():
    text = ARM.read_text().replace('h: ["l1*cos(q1) + l2*cos(q1 + q2)", "l1*sin(q1) + l2*sin(q1 + q2)"]',
                                   'h: ["q1 + l1*sin(q2)", "q2"]')
    d = syncgen.design(syncgen.loads_spec(text))
    assert d.task_check.proof == "det J = 1 for every q (proved symbolically)"
    assert syncgen.design(syncgen.load_spec(ARM)).task_check.proof == ""      # l1 l2 sin(q2): not constant


def test_tangent_singularity_between_grid_points_is_found():
    """det J = 3 q2^2 never changes sign, and the grid steps over q2 = 0: the local search finds it."""
    text = ARM.read_text().replace('h: ["l1*cos(q1) + l2*cos(q1 + q2)", "l1*sin(q1) + l2*sin(q1 + q2)"]',
                                   'h: ["q1", "q2^3"]').replace("q2: [0.2, 2.8]", "q2: [-0.7, 1.3137]") \
        .replace("initial_position: [0.2, 1.4]", "initial_position: [0.2, 0.5]")
    with pytest.raises(syncgen.SpecError, match=r"singular in the domain near .*q2 = -?[0-9.e-]+") as err:
        syncgen.design(syncgen.loads_spec(text))
    q2 = float(err.value.message.split("q2 = ")[1].split(" ")[0])
    assert abs(q2) < 1e-3
