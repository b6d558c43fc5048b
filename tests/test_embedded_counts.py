"""A `real: float` controller with a `sensors` section (16-bit counters that wrap, an observer
estimator) on a Cortex-M4F under QEMU: tests/embedded/counts_driver.c closes the loop on a plant of
its own inside the target program, hands the controller raw uint32_t counter values through
<name>_step_counts, and the torques, position estimates and counter values computed on the target
are compared with the same program compiled for the host.

The controller's step calls no libm function here (the saturation is written as comparisons), the
estimator's and the law's arithmetic is IEEE single precision on both (x86 SSE, the M4F's FPv4-SP,
-ffp-contract=off), the driver's plant and encoder use only + - * / and integers: so the two runs
must agree bit for bit, not within a tolerance (test_embedded_target.py's tolerance is for
libm calls, powf, that may differ in the last bit between newlib and glibc)."""

import math
import re

import numpy as np
import pytest

import syncgen

from embedded import harness

DRIVER = harness.HERE / "counts_driver.c"

SPEC = """\
syncgen: 1
name: emb_counts
description: >
  Float controller reading two 16-bit encoder counters (the paper's rig's encoder, 2048 counts per
  motor revolution, gear 43), axis 2 counting down; an observer estimates velocity and disturbance.
sample_time: 1.0e-4
real: float
axes:
  - {name: q1, inertia: 1.0e-3, torque_limit: 2.0}
  - {name: q2, inertia: 1.0e-3, torque_limit: 2.0}
coupling: {mode: tracking}
control:
  C: 50
  law: {type: linear, K: 20}
  observer_gain: 1500
sensors: {counts_per_rev: 2048, gear: 43, counter_bits: 16, direction: [1, -1],
          estimator: {type: observer, bandwidth: 200}}
"""
CPU = 2048 * 43 / (2 * math.pi)                 # counts per rad, as the spec declares
DIRECTION = (1, -1)
COUNTER_START = (0xFF00, 0x0123)                # the counters' values at start: not zero
MOVE = (16.0, -13.0)                            # rad: 3.4 and 2.8 times the 16-bit range (4.68 rad)
STEPS, MOVE_STEPS, EVERY = 10000, 4000, 10      # 1 s at 10 kHz: a 0.4 s move, 0.6 s at rest
Q0 = (0.3, -0.2)                                # the driver's start positions (rad)
LIMIT = 2.0


# the same controller supervised (limits the run stays within: the supervisor's comparisons, timer and
# flags run on the target at every step, bit for bit as on x86; its trips are tested on the host)
SUPERVISED = SPEC + "supervision: {following_error: 0.5, count_jump: 2000, sync_effort: {fraction: 1.5, time: 0.1}}\n"


@pytest.fixture(scope="module", params=["plain", "supervised"])
def counts_build(tmp_path_factory, request):
    tmp = tmp_path_factory.mktemp("counts")
    path = tmp / "emb_counts.yaml"
    path.write_text(SPEC if request.param == "plain" else SUPERVISED)
    out = syncgen.build(syncgen.load_spec(path), tmp / "out")
    code = (out / "emb_counts.c").read_text()
    assert "emb_counts_step_counts(" in code and "uint32_t" in code
    assert ("emb_counts__supervise(" in code) == (request.param == "supervised")
    # at most correctly rounded libm calls (the same result in newlib and glibc): the basis of the
    # bit-for-bit comparison below
    code = re.sub(r"/\*.*?\*/", " ", code, flags=re.S)
    calls = set(re.findall(r"\b([a-z0-9]+f)\s*\(", code)) - {"sizeof", "if"}
    assert calls <= {"fminf", "fmaxf", "fabsf", "sqrtf"}, f"libm calls that may round differently: {calls}"
    return out


def _defines(build_dir):
    return [*harness.driver_defines(build_dir, "emb_counts"),
            f"-DSG_CPU={','.join(repr(CPU) for _ in DIRECTION)}", "-DSG_BITS=16",
            f"-DSG_DIR={','.join(map(str, DIRECTION))}",
            f"-DSG_START={','.join(f'0x{c:04X}u' for c in COUNTER_START)}",
            f"-DSG_MOVE={','.join(map(repr, MOVE))}",
            f"-DSG_STEPS={STEPS}", f"-DSG_MOVE_STEPS={MOVE_STEPS}", f"-DSG_EVERY={EVERY}"]


def _build_host(build_dir, out):
    harness.need("gcc")
    harness.run(["gcc", *harness.COMMON, *harness.GNU_WARNINGS, *_defines(build_dir), DRIVER,
                 build_dir / "emb_counts.c", "-o", out, "-lm"])
    return out


def _build_arm(build_dir, out):
    harness.need("arm-none-eabi-gcc")
    harness.run(["arm-none-eabi-gcc", *harness.ARM_FLAGS, *harness.COMMON, *harness.GNU_WARNINGS,
                 *_defines(build_dir), *harness.ARM_LINK, harness.STARTUP, DRIVER, build_dir / "emb_counts.c",
                 "-o", out, "-lm"])
    return out


def _words(hexes, dtype, utype):
    return np.array([int(h, 16) for h in hexes], dtype=utype).view(dtype)


def _parse(output):
    """counts_driver.c's output: per recorded step (k, status, tau bits, counter values, position
    bits) as arrays, and the final lines."""
    ks, status, tau, counts, pos, tail = [], [], [], [], [], {}
    for line in output.splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] in ("q", "travel", "moved", "wraps", "sizes"):
            tail[parts[0]] = parts[1:]
            continue
        a, b, c = line.split("|")
        head = a.split()
        ks.append(int(head[0]))
        status.append(int(head[1]))
        assert all(len(h) == 8 for h in head[2:] + b.split() + c.split()), line
        tau.append([int(h, 16) for h in head[2:]])
        counts.append([int(h, 16) for h in b.split()])
        pos.append([int(h, 16) for h in c.split()])
    assert set(tail) == {"q", "travel", "moved", "wraps", "sizes"} and tau, f"incomplete output:\n{output[-2000:]}"
    u32 = np.uint32
    return {"k": np.array(ks), "status": np.array(status),
            "tau_bits": np.array(tau, dtype=u32), "tau": np.array(tau, dtype=u32).view(np.float32).astype(float),
            "counts": np.array(counts, dtype=np.uint64),
            "pos_bits": np.array(pos, dtype=u32), "pos": np.array(pos, dtype=u32).view(np.float32).astype(float),
            "q": _words(tail["q"], np.float64, np.uint64),
            "travel": _words(tail["travel"], np.int64, np.uint64),
            "moved": _words(tail["moved"], np.int64, np.uint64),
            "wraps": [int(w) for w in tail["wraps"]], "sizes": [int(s) for s in tail["sizes"]]}


@pytest.fixture(scope="module")
def runs(counts_build, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("counts_run")
    arm = _parse(harness.run_qemu(_build_arm(counts_build, tmp / "prog.elf")))
    host = _parse(harness.run_host(_build_host(counts_build, tmp / "host")))
    return arm, host


def test_counts_are_uint32_and_wrap_the_16_bit_counter_on_the_target(runs):
    arm, _ = runs
    assert arm["sizes"] == [4, 4], f"sizeof counts[0], travel_hi[0] on the Cortex-M4F: {arm['sizes']}"
    assert np.all(arm["counts"] <= 0xFFFF), "a 16-bit counter's value above 0xFFFF"
    assert arm["counts"][0].tolist() == list(COUNTER_START), f"counter values at start {arm['counts'][0]}"
    # the counter wrapped several times on every axis, and the travel (two words) is the exact count moved
    assert min(arm["wraps"]) >= 2, f"counter wraps per axis: {arm['wraps']}"
    assert np.array_equal(arm["travel"], arm["moved"]), (arm["travel"], arm["moved"])
    expect = np.round(np.array(MOVE) * CPU)
    assert np.all(np.abs(arm["travel"] - expect) < 100), (arm["travel"], expect)
    print(f"\nwraps per axis {arm['wraps']}, travel {arm['travel'].tolist()} counts")


def test_closed_loop_on_counts_tracks_within_the_torque_limit(runs):
    arm, _ = runs
    assert np.all(arm["status"] == 0), "a step_counts call failed on the Cortex-M4F"
    assert np.all(np.abs(arm["tau"]) <= LIMIT), np.abs(arm["tau"]).max(axis=0)
    target = np.array(Q0) + np.array(MOVE)
    final_err = (arm["q"] - target) * CPU
    assert np.all(np.abs(final_err) <= 2.0), f"final error {final_err} counts"
    # settled: over the last 0.2 s the controller's own position estimate stays within 2 counts
    tail = arm["k"] >= STEPS - 2000
    tail_err = np.abs(arm["pos"][tail] - target).max(axis=0) * CPU
    assert np.all(tail_err <= 2.0), f"estimated error over the last 0.2 s {tail_err} counts"
    # the position estimate follows the true position within a count at rest (the last records)
    pos_err = (arm["pos"][-1] - arm["q"]) * CPU
    assert np.all(np.abs(pos_err) <= 1.0), f"position estimate {pos_err} counts from the true position"
    print(f"\nfinal error {final_err} counts, over the last 0.2 s {tail_err} counts, estimate - true {pos_err} counts, "
          f"peak |tau| {np.abs(arm['tau']).max(axis=0)} N m")


def test_cortex_m4f_under_qemu_is_bit_identical_to_x86(runs):
    arm, host = runs
    assert np.array_equal(arm["k"], host["k"]) and np.array_equal(arm["status"], host["status"])
    assert np.array_equal(arm["counts"], host["counts"]), "the counter values differ"
    diff = np.argwhere(arm["tau_bits"] != host["tau_bits"])
    assert diff.size == 0, (f"{len(diff)} torques differ, first at record {diff[0][0]} (k = {arm['k'][diff[0][0]]}): "
                            f"arm {arm['tau'][diff[0][0]]} x86 {host['tau'][diff[0][0]]}")
    assert np.array_equal(arm["pos_bits"], host["pos_bits"]), "the position estimates differ"
    assert np.array_equal(arm["q"].view(np.uint64), host["q"].view(np.uint64))
    assert np.array_equal(arm["travel"], host["travel"]) and arm["wraps"] == host["wraps"]
