"""Independent black-box client of the generated controller.

A user's view: write a spec, run ``syncgen build``, compile the generated ``<name>.c`` into a
program of one's own (``tests/client/client.c``, strict C99, gcc and clang) and drive it on a
plant of one's own (not syncgen's ``<name>_sim.c``). The client prints its measured figures
as one JSON line and exits 0 only when every promise holds; this test checks the same
promises again here so that a failure shows the numbers:

* steady-state error below 1e-5 rad on every axis (max |e| over the last 0.5 s of 4 s);
* ``|tau| <= torque_limit`` at every sample on every axis;
* a bumpless start: the first-step torque is at most what the plain P-part of the law
  (``K C e0``, in the mode's coordinates, mapped to torque) commands, far below the spike of a
  start with the observers' internal states at zero (``(K + L) C e0``: about 1e3 N m for the
  spec without torque limit), and within the torque limit over the first 10 samples;
* coupled control survives losing axis 0's tracking controller at 2.51 s: every axis back
  within 1e-3 rad by 6 s, the plant finite;
* two instances are independent; a non-finite input gives a nonzero status, zero torque
  and a byte-identical state.

Only the C API of DESIGN.md ("Generated C API (contract)") and the keys of "Spec format v1"
are used. The spec's gains are read here with plain PyYAML (not syncgen's loader) to work out
the P-part and the spike.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

HERE = Path(__file__).resolve().parent
CLIENT_DIR = HERE / "client"
CLIENT_C = CLIENT_DIR / "client.c"
SPEC_DIR = CLIENT_DIR / "specs"

CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2"]

SSE_MAX = 1e-5          # rad, max |e| over the last WINDOW s of DURATION s
DURATION, WINDOW = 4.0, 0.5
# coupled control: axis 0's tracking controller lost at 2.51 s; at 4 s a load step of 0.1 N m on
# that axis, which only what remains of the controller (the sync loop) can bring back: without
# it the check could not tell keeping the sync part from dropping all of the axis's feedback.
LOSS = {"loss_at": 2.51, "loss_axis": 0, "loss_duration": 6.0, "loss_tol": 1e-3,
        "step_at": 4.0, "step_torque": 0.1}

# spec file stem -> constant reference, and whether to run the loss-of-tracking scenario
CASES = {
    "client_tracking": ([1.0, -1.5, 2.0, 3.0], False),
    "client_sync": ([1.0, -1.5, 2.0, 3.0], False),
    "client_coupled_error": ([1.0, -1.5, 2.0, 3.0], False),
    "client_cc": ([1.0, -1.5, 2.0, 3.0], True),
    "client_nolimit": ([1.5, -2.5, 3.5, 5.5], False),
    "client_float3": ([1.0, -1.5, 2.0], False),
}
COMPILERS = ["gcc", "clang"]


# ----------------------------------------------------------------------------- spec math
def _vec(value, n):
    a = np.asarray(value, dtype=float)
    return np.full(n, float(a)) if a.ndim == 0 else a


def _hadamard(n):
    h = np.array([[1.0]])
    while h.shape[0] < n:
        h = np.block([[h, h], [h, -h]])
    assert h.shape[0] == n, "hadamard needs a power of two"
    return h


def _common_difference(n):
    t = np.zeros((n, n))
    t[0, :] = 1.0
    for k in range(1, n):
        t[k, k - 1], t[k, k] = 1.0, -1.0
    return t


def _matrix(coupling, n):
    m = coupling.get("matrix")
    if m is None:
        return np.eye(n)
    if m == "hadamard":
        return _hadamard(n)
    if m == "common_difference":
        return _common_difference(n)
    return np.asarray(m, dtype=float)


def _loop_first_torque(a, g, c, k, l, e0, extra_gain=0.0):
    """Torque of one loop on e_z = G e at the first sample from rest: f = -(K + x) sigma with
    sigma = C G e0, tau = A_n G^-1 f, where x = 0 for a bumpless start and x = L when the
    observer's internal state starts at zero (fhat(0) = -L sigma(0))."""
    sigma = c * (g @ e0)
    f = -(k + extra_gain * l) * sigma
    return a * np.linalg.solve(g, f)


def first_step_figures(spec, ref):
    """Per axis: |tau| of the plain P-part at the first sample, and |tau| of a start that is
    not bumpless (observer states at zero), both from rest at q = 0 (the disturbance
    observer's estimate is zero at rest either way)."""
    n = len(spec["axes"])
    a = np.array([ax["inertia"] for ax in spec["axes"]], dtype=float)
    e0 = -np.asarray(ref, dtype=float)
    coupling = spec["coupling"]
    mode = coupling["mode"]
    ctl = spec["control"]
    t = _matrix(coupling, n)

    def gains(loop):
        return (_vec(loop["C"], n), _vec(loop["law"]["K"], n), _vec(loop["observer_gain"], n))

    c, k, l = gains(ctl)
    if mode == "tracking":
        loops = [(np.eye(n), c, k, l, 1.0)]
    elif mode == "sync":
        loops = [(t, c, k, l, 1.0)]
    elif mode == "coupled_error":
        s = np.diag(np.sign(np.diag(t)))
        alpha = _vec(coupling["alpha"], n)
        omega = np.eye(n) + np.diag(alpha) @ s @ t
        loops = [(omega, c, k, l, 1.0)]
    elif mode == "coupled_control":
        sync = dict(ctl)
        sync.update(ctl.get("sync", {}))
        cs, ks, ls = gains(sync)
        loops = [(np.eye(n), c, k, l, 1.0), (t, cs, ks, ls, float(coupling["lambda"]))]
    else:  # pragma: no cover - the client covers joint-space modes
        raise ValueError(mode)
    p_part = sum(w * _loop_first_torque(a, g, cc, kk, ll, e0) for g, cc, kk, ll, w in loops)
    spike = sum(w * _loop_first_torque(a, g, cc, kk, ll, e0, 1.0) for g, cc, kk, ll, w in loops)
    return np.abs(p_part), np.abs(spike)


# ----------------------------------------------------------------------------- build & run
def _syncgen():
    """The `syncgen` console script of the interpreter running the tests (else the PATH's)."""
    beside = Path(sys.executable).parent / "syncgen"
    if beside.exists():
        return str(beside)
    found = shutil.which("syncgen")
    if found is None:
        pytest.fail("syncgen console script not found: run the README's set-up command")
    return found


@pytest.fixture(scope="module")
def builds(tmp_path_factory):
    cache = {}

    def get(stem):
        if stem not in cache:
            out = tmp_path_factory.mktemp(f"gen_{stem}")
            proc = subprocess.run([_syncgen(), "build", str(SPEC_DIR / f"{stem}.yaml"), "-o", str(out)],
                                  capture_output=True, text=True, timeout=120)
            assert proc.returncode == 0, f"syncgen build {stem} failed:\n{proc.stdout}\n{proc.stderr}"
            spec = yaml.safe_load((SPEC_DIR / f"{stem}.yaml").read_text())
            cache[stem] = (out / spec["name"], spec)
        return cache[stem]

    return get


def compile_client(cc, build_dir, name, exe):
    upper = name.upper()
    cmd = [cc, *CFLAGS, "-I", str(build_dir), f'-DHDR="{name}.h"', f"-DPFX={name}", f"-DUPFX={upper}",
           str(CLIENT_C), str(build_dir / f"{name}.c"), "-lm", "-o", str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stdout}\n{proc.stderr}"


def _csv(v):
    return ",".join(repr(float(x)) for x in v)


@pytest.mark.parametrize("cc", COMPILERS)
@pytest.mark.parametrize("stem", sorted(CASES))
def test_client(stem, cc, builds, tmp_path):
    if shutil.which(cc) is None:
        pytest.fail(f"{cc} is not installed: the client is compiled with gcc and clang")
    build_dir, spec = builds(stem)
    name = spec["name"]
    ref, with_loss = CASES[stem]
    n = len(spec["axes"])
    assert len(ref) == n
    limits = [ax.get("torque_limit") for ax in spec["axes"]]
    has_limit = all(x is not None for x in limits)
    assert has_limit or all(x is None for x in limits), "client specs limit all axes or none"
    p_part, spike = first_step_figures(spec, ref)

    exe = tmp_path / f"client_{name}_{cc}"
    compile_client(cc, build_dir, name, exe)
    args = [f"inertia={_csv(ax['inertia'] for ax in spec['axes'])}", f"ref={_csv(ref)}",
            f"p0={_csv(p_part)}", f"spike={_csv(spike)}", f"duration={DURATION}", f"window={WINDOW}",
            f"sse_max={SSE_MAX}"]
    if has_limit:
        args.append(f"limit={_csv(limits)}")
    if with_loss:
        args += [f"{k}={v}" for k, v in LOSS.items()]
    proc = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=60)
    assert proc.returncode in (0, 1), f"client crashed or misused (rc {proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    assert lines, proc.stdout + proc.stderr
    r = json.loads(lines[-1])
    print(f"\n{stem} [{cc}]: {json.dumps(r)}")

    # convergence on the client's plant
    assert r["finite"] and r["bad_status"] == 0, r
    sse = r["steady_state_error"]
    assert max(sse) < SSE_MAX, f"steady-state error per axis {sse} (limit {SSE_MAX})"

    # torque limit at every sample
    if has_limit:
        assert r["limit_violations"] == 0, f"{r['limit_violations']} samples above the limit; max {r['max_abs_tau']}"
        for k in range(n):
            assert r["max_abs_tau"][k] <= limits[k], (k, r["max_abs_tau"], limits)
            assert r["first10_max_abs_tau"][k] <= limits[k], (k, r["first10_max_abs_tau"], limits)

    # bumpless start
    first = [abs(x) for x in r["first_tau"]]
    for k in range(n):
        assert first[k] <= p_part[k] * (1 + r["rel_tol"]) + 1e-12, f"axis {k}: first torque {first[k]} > P-part {p_part[k]}"
        assert first[k] <= spike[k] / 20, f"axis {k}: first torque {first[k]} not far below the spike {spike[k]}"
    assert max(first) <= max(spike) / 50, f"first torque {first} not far below the spike {list(spike)}"
    if not has_limit:
        # the scenario is the one DESIGN.md warns about: ~1e3 N m without a bumpless start
        assert max(spike) >= 1e3, spike
        # the first 10 samples stay at the P-part's level: the disturbance observer adds the
        # x1.25 true inertia and the friction and load (< 0.1 N m) within about 1 ms
        for k in range(n):
            assert r["first10_max_abs_tau"][k] <= 1.5 * p_part[k], (k, r["first10_max_abs_tau"], list(p_part))

    # losing axis 0's tracking controller (coupled control)
    if with_loss:
        loss = r["loss"]
        assert loss["finite"] and loss["bad_status"] == 0, loss
        assert max(loss["final_error"]) < LOSS["loss_tol"], f"errors at {LOSS['loss_duration']} s: {loss['final_error']}"
        assert max(loss["tail_error"]) < LOSS["loss_tol"], f"errors over the last {WINDOW} s: {loss['tail_error']}"
        if has_limit:
            assert loss["limit_violations"] == 0, loss

    if spec.get("real") == "float":
        assert r["real_bytes"] == 4, r["real_bytes"]

    # instances and non-finite input
    assert r["independent"], r
    assert r["nonfinite_cases"] >= 2 * (12 * n + 1) and r["nonfinite_failures"] == 0, r
    assert r["overflow_failures"] == 0, r
    assert r["resume_identical"] and r["fresh_start_kept"] and r["out_of_range_ignored"], r

    assert proc.returncode == 0 and r["failures"] == 0, r["failed"]
    assert math.isfinite(r["sync_error"])


# ----------------------------------------------------------------------------- encoder counts
# tests/client/counts_client.c drives <name>_step_counts from an encoder model of its own (16-bit
# counters that wrap, a non-zero start value, the spec's direction, homing with set_position) on its
# own plant, against the spec's controller and its twin with 32-bit counters (the same spec but for
# counter_bits and name, derived here with PyYAML). Promises: steady-state error within 2 counts on
# every axis (true position, over the last WINDOW s), |tau| <= torque_limit, the position estimate
# (the state's `position`) within 1 count of the true position at the end, the 16-bit and 32-bit runs
# bit-identical, a non-finite ref or dref rejected with status 1, zero torque and a byte-identical state.
COUNTS_CLIENT_C = CLIENT_DIR / "counts_client.c"
COUNTS_STEM = "client_counts"
COUNTS_MOVE = [35.0, 30.0, -28.0, 40.0]      # rad from the start: 2 to 7 times each 16-bit counter's range
COUNTS_RUN = {"duration": 2.5, "move_time": 0.8, "window": 0.5}
SSE_COUNTS, POSITION_COUNTS = 2.0, 1.0


def sensor_figures(spec):
    """(counts per unit, direction, counter bits) per axis, from the spec's sensors section."""
    n = len(spec["axes"])
    sn = spec["sensors"]
    if "counts_per_unit" in sn:
        cpu = _vec(sn["counts_per_unit"], n)
    else:
        cpu = _vec(sn["counts_per_rev"], n) * _vec(sn.get("gear", 1.0), n) / (2 * math.pi)
    return cpu, _vec(sn.get("direction", 1), n), _vec(sn.get("counter_bits", 32), n)


def _cli_build(spec_path, out):
    proc = subprocess.run([_syncgen(), "build", str(spec_path), "-o", str(out)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, f"syncgen build {spec_path.name} failed:\n{proc.stdout}\n{proc.stderr}"


@pytest.fixture(scope="module")
def counts_builds(tmp_path_factory):
    """(build dir, name) of the spec's controller and of its 32-bit twin, and the spec."""
    tmp = tmp_path_factory.mktemp("gen_counts")
    spec = yaml.safe_load((SPEC_DIR / f"{COUNTS_STEM}.yaml").read_text())
    assert spec["sensors"]["counter_bits"] == 16 and spec["sensors"]["estimator"]["type"] == "observer"
    twin = dict(spec, name=spec["name"] + "32", sensors=dict(spec["sensors"], counter_bits=32))
    twin_path = tmp / f"{twin['name']}.yaml"
    twin_path.write_text(yaml.safe_dump(twin, sort_keys=False))
    _cli_build(SPEC_DIR / f"{COUNTS_STEM}.yaml", tmp / "b16")
    _cli_build(twin_path, tmp / "b32")
    return (tmp / "b16" / spec["name"], spec["name"]), (tmp / "b32" / twin["name"], twin["name"]), spec


@pytest.mark.parametrize("cc", COMPILERS)
def test_counts_client(cc, counts_builds, tmp_path):
    if shutil.which(cc) is None:
        pytest.fail(f"{cc} is not installed: the client is compiled with gcc and clang")
    (dir16, name16), (dir32, name32), spec = counts_builds
    n = len(spec["axes"])
    assert n == len(COUNTS_MOVE)
    limits = [float(ax["torque_limit"]) for ax in spec["axes"]]
    cpu, direction, bits = sensor_figures(spec)
    assert -1 in direction and np.all(bits == 16)

    exe = tmp_path / f"counts_client_{cc}"
    cmd = [cc, *CFLAGS, "-I", str(dir16), "-I", str(dir32),
           f'-DHDR="{name16}.h"', f"-DPFX={name16}", f"-DUPFX={name16.upper()}",
           f'-DHDR32="{name32}.h"', f"-DPFX32={name32}", f"-DUPFX32={name32.upper()}",
           str(COUNTS_CLIENT_C), str(dir16 / f"{name16}.c"), str(dir32 / f"{name32}.c"), "-lm", "-o", str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stdout}\n{proc.stderr}"
    args = [f"inertia={_csv(ax['inertia'] for ax in spec['axes'])}", f"limit={_csv(limits)}", f"cpu={_csv(cpu)}",
            f"dir={_csv(direction)}", f"move={_csv(COUNTS_MOVE)}", "bits=16",
            f"sse_counts={SSE_COUNTS}", f"pos_counts={POSITION_COUNTS}", *(f"{k}={v}" for k, v in COUNTS_RUN.items())]
    proc = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=60)
    assert proc.returncode in (0, 1), f"client crashed or misused (rc {proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    assert lines, proc.stdout + proc.stderr
    r = json.loads(lines[-1])
    print(f"\n{COUNTS_STEM} [{cc}]: {json.dumps(r)}")

    # the client used the spec's encoders, and its counters are uint32 and wrapped
    assert r["n_axes"] == n and r["counts_bytes"] == 4, r
    assert np.allclose(r["counts_per_unit"], cpu, rtol=1e-15) and r["direction"] == list(direction), r
    assert min(r["wraps16"]) >= 2, f"16-bit counter wraps per axis {r['wraps16']}"
    assert min(r["wraps32"]) >= 1, f"32-bit counter wraps per axis {r['wraps32']}"

    # convergence on the client's plant, to within 2 counts of the true position
    assert r["finite"] and r["bad_status"] == 0, r
    sse = r["steady_state_error_counts"]
    assert max(sse) <= SSE_COUNTS, f"steady-state error per axis {sse} counts (limit {SSE_COUNTS})"
    assert max(r["settled_at"]) <= COUNTS_RUN["duration"] - COUNTS_RUN["window"], r["settled_at"]

    # torque limit at every sample, and the scenario makes it bind
    assert r["limit_violations"] == 0, f"{r['limit_violations']} samples above the limit; max {r['max_abs_tau']}"
    for k in range(n):
        assert r["max_abs_tau"][k] <= limits[k], (k, r["max_abs_tau"], limits)
    assert r["saturated_samples"] > 0, "the move never reached a torque limit: the limit check proves nothing"

    # the position estimate at the end, within a count of the true position
    pe = r["final_position_error_counts"]
    assert max(pe) <= POSITION_COUNTS, f"|position estimate - true position| per axis {pe} counts"

    # 16-bit and 32-bit counters: the same trajectory, bit for bit
    assert r["identical_16_32"], f"16-bit and 32-bit runs differ from sample {r['first_difference']}"
    r32 = r["run32"]
    assert r32["finite"] and r32["bad_status"] == 0 and r32["limit_violations"] == 0, r32
    assert r32["steady_state_error_counts"] == sse and r32["final_position_error_counts"] == pe, r32

    # non-finite ref / dref mid-move: status 1, zero torque, byte-identical state; ignored homing
    cases = 2 * 3 * n + 1
    assert r["nonfinite_cases"] == cases and r["nonfinite_status1"] == cases, r
    assert r["nonfinite_failures"] == 0 and r["resume_identical"], r
    assert r["homing_ignored_cases"] == 6 and r["homing_failures"] == 0, r

    assert proc.returncode == 0 and r["failures"] == 0, r["failed"]


# tests/client/supervision_client.c drives a supervised controller (<name>_step, exact q and dq) on a
# beam of its own, loses drive 0 at speed and checks the trip: no false trip before the loss, status 3
# within 5 ms and latched after it, the sync or following-error bit (no encoder bit: no counts), the brake
# torque -sat(m r dq) at every step after the trip, both carriages at rest within 0.5 s, a NaN while
# latched still status 1 with zero torque and the flags unchanged, and clear_fault letting it run again.
SUPERVISION_CLIENT_C = CLIENT_DIR / "supervision_client.c"
SUPERVISION_STEM = "client_supervised"


@pytest.mark.parametrize("cc", COMPILERS)
def test_supervision_client(cc, tmp_path):
    if shutil.which(cc) is None:
        pytest.fail(f"{cc} is not installed: the client is compiled with gcc and clang")
    spec = yaml.safe_load((SPEC_DIR / f"{SUPERVISION_STEM}.yaml").read_text())
    name = spec["name"]
    _cli_build(SPEC_DIR / f"{SUPERVISION_STEM}.yaml", tmp_path / "b")
    exe = tmp_path / f"supervision_client_{cc}"
    cmd = [cc, *CFLAGS, "-I", str(tmp_path / "b" / name), f'-DHDR="{name}.h"', f"-DPFX={name}",
           f"-DUPFX={name.upper()}", str(SUPERVISION_CLIENT_C), str(tmp_path / "b" / name / f"{name}.c"), "-lm",
           "-o", str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stdout}\n{proc.stderr}"
    sup, ax = spec["supervision"], spec["axes"][0]
    proc = subprocess.run([str(exe), f"mass={ax['inertia']}", f"limit={ax['torque_limit']}",
                           f"rate={sup['brake_rate']}"], capture_output=True, text=True, timeout=60)
    assert proc.returncode in (0, 1), f"client crashed or misused (rc {proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    r = json.loads([ln for ln in proc.stdout.splitlines() if ln.startswith("{")][-1])
    print(f"\n{SUPERVISION_STEM} [{cc}]: {json.dumps(r)}")
    assert 0 < r["trip_ms"] <= 5.0 and r["flags"] & 0x2, r
    assert 0 < r["rest_after"] <= 0.5, r
    assert r["ok"], r


# ----------------------------------------------------------------------------- a compliant plant
# client.c's two-mass plant (load_share, stiffness, damping): half of each axis's true inertia behind a shaft,
# the controller reading the motor. Promises: the motor settles as on the rigid plant, the load settles at
# ref - load / k (the shaft's static twist under the client's load torque) within SSE_MAX, every torque within
# its limit, and the run really twists the shaft (a rigid plant would pass the rest as well).
COMPLIANT_STEM = "client_compliant"
COMPLIANT = {"load_share": 0.5, "stiffness": 200.0, "damping": 0.01}
CLIENT_SCALE = (1.25, 0.8)         # client.c's true inertia pattern
CLIENT_LOAD = (0.05, -0.03, 0.02, -0.04)


@pytest.mark.parametrize("cc", COMPILERS)
def test_client_compliant(cc, builds, tmp_path):
    if shutil.which(cc) is None:
        pytest.fail(f"{cc} is not installed: the client is compiled with gcc and clang")
    build_dir, spec = builds(COMPLIANT_STEM)
    name, n = spec["name"], len(spec["axes"])
    ref = [1.0, -1.5, 2.0, 3.0]
    limits = [ax["torque_limit"] for ax in spec["axes"]]
    p_part, spike = first_step_figures(spec, ref)
    exe = tmp_path / f"client_{name}_{cc}"
    compile_client(cc, build_dir, name, exe)
    share, k, d = COMPLIANT["load_share"], COMPLIANT["stiffness"], COMPLIANT["damping"]
    args = [f"inertia={_csv(ax['inertia'] for ax in spec['axes'])}", f"ref={_csv(ref)}", f"p0={_csv(p_part)}",
            f"spike={_csv(spike)}", f"duration={DURATION}", f"window={WINDOW}", f"sse_max={SSE_MAX}",
            f"limit={_csv(limits)}", f"load_share={_csv([share] * n)}", f"stiffness={_csv([k] * n)}",
            f"damping={_csv([d] * n)}"]
    proc = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=60)
    assert proc.returncode in (0, 1), f"client crashed or misused (rc {proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    r = json.loads([ln for ln in proc.stdout.splitlines() if ln.startswith("{")][-1])
    print(f"\n{COMPLIANT_STEM} [{cc}]: {json.dumps(r)}")

    # the client's plant is the two-mass drive it was asked for: its resonance is the undamped closed form
    true = [ax["inertia"] * CLIENT_SCALE[i % 2] for i, ax in enumerate(spec["axes"])]
    expected = [math.sqrt(k / ((1 - share) * a) + k / (share * a)) / (2 * math.pi) for a in true]
    assert np.allclose(r["compliant"]["resonance_hz"], expected, rtol=1e-12), (r["compliant"], expected)
    # ... and the run twists the shaft far beyond the settling tolerance (it is not a rigid plant in disguise)
    assert min(r["compliant"]["max_twist"]) > 100 * SSE_MAX, r["compliant"]

    assert r["finite"] and r["bad_status"] == 0, r
    assert max(r["steady_state_error"]) < SSE_MAX, r["steady_state_error"]
    assert r["limit_violations"] == 0, r
    # the load behind the shaft reaches the reference too, offset by the static twist load / k
    assert max(r["compliant"]["load_tail_error"]) < SSE_MAX, r["compliant"]
    twist = [abs(CLIENT_LOAD[i % 4]) / k for i in range(n)]
    assert min(twist) >= 10 * SSE_MAX     # the offset is real: a client that ignored it would fail
    assert r["independent"] and r["nonfinite_failures"] == 0 and r["resume_identical"], r
    assert proc.returncode == 0 and r["failures"] == 0, r["failed"]
