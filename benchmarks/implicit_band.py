#!/usr/bin/env python3
"""The implicit sliding law's band against the sample time (issue 17): measured in this run, nothing asserted.

    .venv/bin/python benchmarks/implicit_band.py      # from the project root: about a minute on 2 cores

The paper's rig with the implicit sliding law (specs/paper4_sliding_implicit.yaml: its plant with the inertia
errors, friction and springs, its U, C, L and DOB gains), driven along a moving reference
[0.1, 0.2, 0.3, 0.4] sin(4 pi t) rad for 1 s, at the spec's Ts, Ts/10 and Ts/100. Printed per law: the band,
max |sigma| over the last 0.5 s (sigma = C e_z + de_z from the plant's true q and dq, every recorded sample),
its shrink factor per decade of Ts, and the mean |tau[k+1] - tau[k]| at rest (the spec's constant reference,
the last second, at the spec's Ts):
- explicit `U sign(sigma)`: band O(Ts) at best, and the torque switching by up to 2 a |G^-1| U;
- implicit, `compensation: observer` (the default): the residual r of the equivalent control observed with the
  spec's L, so it lags a changing r by r'/L: band beta r'/L, O(Ts);
- implicit, `compensation: one_sample`: rhat[k+1] = r[k], so sigma[k+1] = beta (r[k-1] - r[k]) ~ Ts^2 r':
  O(Ts^2), about 100x per decade (docs/derivation.md, "Implicit sliding mode").
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from syncgen.check import chatter
from syncgen.check.simulate import simulate
from syncgen.spec.loader import loads
from syncgen.synthesis.law import design

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "specs" / "paper4_sliding_implicit.yaml"
DIVISORS = (1, 10, 100)
LAWS = (("explicit U sign", "law: {type: sliding, U: 2000}"),
        ("implicit, observer", "law: {type: sliding, U: 2000, discretization: implicit}"),
        ("implicit, one_sample", "law: {type: sliding, U: 2000, discretization: implicit, compensation: one_sample}"))
LAW_LINE = "law: {type: sliding, U: 2000, discretization: implicit}"
SINE = ("reference: {type: sine, amplitude: [0.1, 0.2, 0.3, 0.4], frequency: 2}\n"
        "  record_interval: {record}\n")


def variant(text: str, law: str, divisor: int | None) -> str:
    """The rig's text with the law replaced and, for a divisor, Ts / divisor and the sine reference over 1 s."""
    assert LAW_LINE in text
    text = text.replace(LAW_LINE, law)
    if divisor is None:
        return text
    ts = float(loads(text).sample_time)
    text = text.replace("sample_time: 28.5e-6", f"sample_time: {ts / divisor!r}")
    text = text.replace("duration: 3", "duration: 1")
    # every sample at Ts and Ts/10, every 10th at Ts/100 (a 3.5 M-step run): the band is smooth there
    record = ts / divisor * (10 if divisor >= 100 else 1)
    start = text.index("reference: {type: constant")
    assert "acceptance: {settling_time_max: 1.5, " in text
    end = text.index("\n", start)
    text = text.replace("acceptance: {settling_time_max: 1.5, ", "acceptance: {")
    return text[:start] + SINE.replace("{record}", repr(record)).rstrip("\n") + text[end:]


def band(text: str) -> np.ndarray:
    d = design(loads(text))
    trace = simulate(d).trace
    sig = chatter.sigma_trace(d, trace)
    last = trace.t >= trace.t[-1] - 0.5
    return np.max(np.abs(sig[last]), axis=0)


def torque_steps(text: str) -> np.ndarray:
    trace = simulate(design(loads(text))).trace
    last = trace.t >= trace.t[-1] - 1.0
    return np.mean(np.abs(np.diff(trace.tau[last], axis=0)), axis=0)


def main() -> int:
    text = SPEC.read_text()
    t0 = time.perf_counter()
    print(f"the rig ({SPEC.name}), reference [0.1, 0.2, 0.3, 0.4] sin(4 pi t), 1 s: max |sigma| over the last "
          "0.5 s, rad/s, per component; (xN) = shrink factor against the row above")
    bands = {}
    for label, law in LAWS:
        rows = []
        for div in DIVISORS:
            b = band(variant(text, law, div))
            rows.append(b)
            ratio = "" if len(rows) == 1 else "  (x" + ", ".join(f"{p / c:.0f}" for p, c in zip(rows[-2], b)) + ")"
            print(f"  {label:22s} Ts/{div:<4d} " + " ".join(f"{v:9.2e}" for v in b) + ratio, flush=True)
        bands[label] = rows
    print("at rest (the spec's constant reference, its Ts): mean |tau[k+1] - tau[k]| over the last second, N m")
    steps = {label: torque_steps(variant(text, law, None)) for label, law in LAWS}
    for label, s in steps.items():
        print(f"  {label:22s} " + " ".join(f"{v:9.2e}" for v in s))
    for label in ("implicit, observer", "implicit, one_sample"):
        ratio = np.min(steps["explicit U sign"] / np.maximum(steps[label], 1e-300))
        print(f"  explicit / {label}: >= {ratio:.3g}x")
    print(f"({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
