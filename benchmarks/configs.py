"""What the step benchmark measures: the implementations, the tolerances, the targets of issue 7,
the benchmark spec and one configuration's record (filled in by run.py, read by report.py)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

FLAGS = ("-std=c99", "-O2", "-ffp-contract=off")
IMPLS = ("sg", "sglaw", "cas", "casd", "dense")
TOLERANCE = {"double": 1e-9, "float": 1e-4}   # relative to the largest |value| of the step
TORQUE_LIMIT = 2.0
TARGETS = {"n4": 1.0, "n64": 0.5, "sim": 1000.0}


def spec_text(n: int, mode: str, real: str) -> str:
    """A spec with the paper's gains: n axes of inertia 1e-3, Hadamard T, C 250, K 6.5, L 2500, DOB 2500."""
    axes = "\n".join(f"  - {{name: a{i}, inertia: 1.0e-3, torque_limit: {TORQUE_LIMIT}}}" for i in range(n))
    coupling = "alpha: 0.8" if mode == "coupled_error" else "lambda: 0.8"
    return f"""syncgen: 1
name: sg
description: benchmark, {n} axes, {mode}, {real}
sample_time: 28.5e-6
real: {real}
axes:
{axes}
disturbance_observer: {{gain: 2500}}
coupling: {{mode: {mode}, matrix: hadamard, {coupling}}}
control:
  C: 250
  law: {{type: linear, K: 6.5}}
  observer_gain: 2500
"""


@dataclass
class Config:
    mode: str
    n: int
    real: str
    dir: Path
    design: object = None
    exe: Path | None = None
    check: dict = field(default_factory=dict)
    ns: dict = field(default_factory=dict)        # impl -> list of ns/step, one per repetition
    ir: dict = field(default_factory=dict)        # impl -> instructions per step
    error: str | None = None

    @property
    def key(self) -> str:
        return f"{self.mode}_{self.n}_{self.real}"

    @property
    def nx(self) -> int:
        return self.design.n_states
