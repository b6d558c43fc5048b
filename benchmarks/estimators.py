"""Velocity estimators from encoder counts: RMS error of the velocity estimate against the true velocity.

The paper's rig (specs/paper4_coupled_error.yaml: inertia 1e-3 kg m^2, sample time 28.5 us) with its
encoder, 2048 counts/rev after x4 decoding and gear 43: one count = 2 pi / 88064 rad. Open loop: the
true motion is the sampled plant a q'' = u under a torque u held over each sample, integrated exactly
(the observer's own model); the measured position is exactly quantized, y = one count x round(q / one
count), and each estimator is the design's CasADi function (`design(spec).estimator.function`, the graph
the generated C is emitted from), run over the whole trajectory with `mapaccum`, fed y and dy = y_k -
y_(k-1) (the observer also the torque u). Four motions, one per axis of the rig: constant 0.1, 1 and 10
rad/s (u = 0) and a 5 Hz sine of 0.5 rad amplitude (u = a q'', peak 15.7 rad/s). The first 0.2 s are
discarded as transient; the RMS is over the rest.

    python benchmarks/estimators.py                  # about 5 s
    python benchmarks/estimators.py --duration 3     # a longer window

Prints a markdown table (rad/s) and the improvement of each observer over the plain backward difference
(its RMS divided by the observer's; the issue asks for >= 10x at every speed), then the sine again with the
observer fed a wrong torque (x 1.2, x 0.8, none): the main table is the observer's best case, an exact model
and the exact torque. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import casadi as ca
import numpy as np

import syncgen
from syncgen.synthesis.estimator import STATES_PER_AXIS

ROOT = Path(__file__).resolve().parent.parent

RIG = ROOT / "specs" / "paper4_coupled_error.yaml"
# the rig's axes and sample time (read from RIG) with this benchmark's encoder and estimator: the estimator
# depends on nothing else (the law, whatever RIG's, is not run)
SPEC = """syncgen: 1
name: rig_estimator
sample_time: {ts!r}
axes:
{axes}
coupling: {{mode: tracking}}
control: {{C: 250, law: {{type: linear, K: 6.5}}, observer_gain: 2500}}
sensors: {{counts_per_rev: 2048, gear: 43, estimator: {{type: {kind}, bandwidth: {bw}}}}}
"""
ESTIMATORS = (("backward difference (dy / Ts)", None, None), ("difference, bw 2000", "difference", 2000),
              ("pll, bw 2000", "pll", 2000), ("observer, bw 200", "observer", 200),
              ("observer, bw 400", "observer", 400))
MOTIONS = ("0.1 rad/s", "1 rad/s", "10 rad/s", "5 Hz sine, 0.5 rad")
SPEEDS = (0.1, 1.0, 10.0)
SINE_HZ, SINE_AMPLITUDE = 5.0, 0.5
TRANSIENT = 0.2
# the sine with the observer fed a wrong torque: the factor on the true a q'' (an inertia or torque-constant
# error of 20%; 0: no torque fed at all), the robustness of the observer's advantage to its model
TORQUE_ERRORS = (1.2, 0.8, 0.0)


def rig_spec(kind: str, bw: float):
    """A spec of the rig's axes and sample time with the rig's encoder and this estimator."""
    rig = syncgen.load_spec(RIG)
    axes = "\n".join(f"  - {{name: {ax.name}, inertia: {ax.inertia!r}}}" for ax in rig.axes)
    return syncgen.loads_spec(SPEC.format(ts=rig.sample_time, axes=axes, kind=kind, bw=bw))


def motions(n_samples: int, ts: float, a: np.ndarray, count: float) -> tuple[np.ndarray, ...]:
    """(q, w, u) of the four axes, N x 4: constant speeds under u = 0 and the sine under u = a q''
    (q'' of the sine at each sample, held over the sample), integrated exactly under the held torque."""
    omega = 2 * math.pi * SINE_HZ
    t = np.arange(n_samples) * ts
    u = np.zeros((n_samples, 4))
    u[:, 3] = a[3] * -SINE_AMPLITUDE * omega ** 2 * np.sin(omega * t)
    acc = u / a
    w0 = np.array([*SPEEDS, SINE_AMPLITUDE * omega])
    # exact integration of the held torque: w_k = w0 + Ts sum_{j<k} acc_j, q_k = q0 + sum_{j<k} (Ts w_j + Ts^2/2 acc_j)
    w = w0 + np.vstack([np.zeros((1, 4)), np.cumsum(ts * acc[:-1], axis=0)])
    q0 = np.array([0.37, -0.21, 0.13, 0.0]) * count          # counts fractions: not on a count edge
    q = q0 + np.vstack([np.zeros((1, 4)), np.cumsum(ts * w[:-1] + 0.5 * ts * ts * acc[:-1], axis=0)])
    return q, w, u


def estimate(est, y: np.ndarray, dy: np.ndarray, u_prev: np.ndarray) -> np.ndarray:
    """The velocity estimates of `est` along y, dy (and the torque of the sample just ended), N x n."""
    n_samples, n = y.shape
    m = STATES_PER_AXIS[est.kind]
    xc, ys, dys, us = ca.SX.sym("xc", n * m), ca.SX.sym("y", n), ca.SX.sym("dy", n), ca.SX.sym("u", n)
    _, dq, _, xn = est.function(ca.vertcat(xc, us) if est.n_torque else xc, ys, dys)
    run = ca.Function("run", [xc, ys, dys, us], [xn, dq]).mapaccum(n_samples)
    _, dq = run(np.zeros(n * m), y.T, dy.T, u_prev.T)
    return np.array(dq).T


def measure(duration: float) -> dict:
    base = rig_spec("difference", 2000)
    ts = base.sample_time
    a = np.array([ax.inertia for ax in base.axes])
    count = base.sensors.count(0)
    n_samples = int(round(duration / ts))
    keep = slice(int(round(TRANSIENT / ts)), n_samples)
    q, w, u = motions(n_samples, ts, a, count)
    r = np.round(q / count)
    y = r * count
    dy = np.diff(r, axis=0, prepend=r[:1]) * count
    u_prev = np.vstack([np.zeros((1, 4)), u[:-1]])           # the torque over the sample just ended
    rows = {}
    for label, kind, bw in ESTIMATORS:
        dq = dy / ts if kind is None else estimate(syncgen.design(rig_spec(kind, bw), emit_c=False).estimator,
                                                   y, dy, u_prev)
        rows[label] = [float(v) for v in np.sqrt(((dq[keep] - w[keep]) ** 2).mean(axis=0))]
    model = {}
    for label, kind, bw in ESTIMATORS:
        if kind == "observer":
            est = syncgen.design(rig_spec(kind, bw), emit_c=False).estimator
            model[label] = [float(np.sqrt(((estimate(est, y, dy, u_prev * f)[keep, 3] - w[keep, 3]) ** 2).mean()))
                            for f in TORQUE_ERRORS]
    return {"sample_time": ts, "count": count, "duration": duration, "samples": n_samples,
            "rms": rows, "quantization_bound": count / (ts * math.sqrt(6.0)), "sine_torque_error": model}


def _times(x: float) -> str:
    return f"{x:.0f}x" if x >= 100 else f"{x:.1f}x"


def markdown(res: dict) -> str:
    rows = res["rms"]
    out = [f"Velocity estimate RMS error, rad/s (sample time {res['sample_time'] * 1e6:g} us, one count "
           f"{res['count']:.4g} rad, {res['duration']:g} s with the first {TRANSIENT:g} s discarded; a count per "
           f"sample is {res['count'] / res['sample_time']:.3g} rad/s; the backward difference's quantization RMS "
           f"one count / (Ts sqrt 6) = {res['quantization_bound']:.3g} rad/s)", "",
           "| estimator | " + " | ".join(MOTIONS) + " |", "|---|" + "---|" * len(MOTIONS)]
    for label, vals in rows.items():
        out.append(f"| {label} | " + " | ".join(f"{v:.3g}" for v in vals) + " |")
    bd = rows[ESTIMATORS[0][0]]
    for label, kind, _ in ESTIMATORS:
        if kind == "observer":
            ratio = [b / o for b, o in zip(bd, rows[label])]
            out.append(f"| improvement, backward difference / {label} | " + " | ".join(_times(x) for x in ratio)
                       + " |")
    out.append("")
    for label, kind, _ in ESTIMATORS:
        if kind == "observer":
            ratio = [b / o for b, o in zip(bd, rows[label])]
            verdict = ", ".join(f"{m}: {_times(x)} ({'reached' if x >= 10 else 'NOT reached'})"
                                for m, x in zip(MOTIONS, ratio))
            out.append(f"Target observer >= 10x better than the backward difference, {label}: {verdict}.")
            out.append("")
    out += [f"The {MOTIONS[3]} with the observer fed a wrong torque (factor x the true a q''; the plain backward "
            f"difference: {bd[3]:.3g} rad/s), RMS rad/s and improvement over the backward difference:", "",
            "| estimator | " + " | ".join(f"torque x {f:g}" for f in TORQUE_ERRORS) + " |",
            "|---|" + "---|" * len(TORQUE_ERRORS)]
    for label, vals in res["sine_torque_error"].items():
        out.append(f"| {label} | " + " | ".join(f"{v:.3g} ({_times(bd[3] / v)})" for v in vals) + " |")
    out.append("")
    return "\n".join(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=1.2, help="seconds simulated, the first 0.2 s discarded")
    p.add_argument("--json", type=Path, help="also write the figures to this file")
    args = p.parse_args()
    if args.duration <= TRANSIENT:
        p.error(f"--duration must exceed the {TRANSIENT:g} s transient")
    start = time.perf_counter()
    res = measure(args.duration)
    print(markdown(res))
    print(f"({time.perf_counter() - start:.1f} s, syncgen {syncgen.__version__}, CasADi {ca.__version__})")
    if args.json:
        args.json.write_text(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
