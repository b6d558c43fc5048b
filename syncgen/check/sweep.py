"""Monte Carlo robustness sweep: the compiled validation simulation over the plant's uncertainty.

Each run draws every uncertain plant parameter uniformly from its range in the spec's
`simulation.uncertainty` (per axis independently), runs the simulation (in parallel over the
cores), and judges it against `acceptance`. The worst run is reported as a `simulation.plant`
block that replays it.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..synthesis.law import Design
from .simulate import plant_values, run_sim

PER_AXIS = ("inertia_scale", "viscous", "coulomb", "load", "step_torque")


@dataclass(frozen=True)
class SweepResult:
    runs: int
    passed: int
    seed: int
    worst_score: float            # largest figure / limit over the acceptance criteria (> 1: failed)
    worst_plant: dict             # the worst run's plant, in spec keys (replayable)
    worst_figures: dict

    @property
    def pass_rate(self) -> float:
        return self.passed / self.runs if self.runs else 1.0


def draw(d: Design, rng: np.random.Generator) -> dict:
    """One plant, in spec keys (inertia_scale, viscous, coulomb, coupling_stiffness, load, step_torque)."""
    spec = d.spec
    p = spec.simulation.plant
    base = {"inertia_scale": list(p.inertia_scale), "viscous": list(p.viscous), "coulomb": list(p.coulomb),
            "load": list(p.load), "step_torque": list(p.step_disturbance.torque if p.step_disturbance else
                                                     [0.0] * spec.n),
            "coupling_stiffness": p.coupling_stiffness}
    for name, lo, hi in spec.simulation.uncertainty.ranges:
        if name in PER_AXIS:
            base[name] = [float(v) for v in rng.uniform(lo, hi, spec.n)]
        else:
            base[name] = float(rng.uniform(lo, hi))
    return base


def _to_sim(d: Design, plant: dict) -> dict:
    values = plant_values(d)
    values["inertia"] = [ax.inertia * s for ax, s in zip(d.spec.axes, plant["inertia_scale"])]
    for key in ("viscous", "coulomb", "load", "step_torque"):
        values[key] = plant[key]
    values["spring"] = [plant["coupling_stiffness"]]
    return values


def score(d: Design, result) -> tuple[float, dict]:
    """The largest figure / limit over the acceptance criteria (inf when the run is not finite). The
    torque limit is not among them: the step saturates to it by construction (verify checks that)."""
    acc, m = d.spec.acceptance, result.metrics
    figures = {"steady_state_error": max(a.steady_state_error for a in m.axes), "sync_error": m.sync_error}
    settling = [a.settling_time for a in m.axes]
    figures["settling_time"] = None if None in settling else max(settling)
    peaks = [a.peak_error for a in m.axes if a.peak_error is not None]
    figures["peak_error"] = max(peaks) if peaks else None
    if not result.summary["finite"] or result.summary["rejected_steps"]:
        return float("inf"), figures
    worst = 0.0
    for key in ("settling_time", "steady_state_error", "sync_error", "peak_error"):
        limit = getattr(acc, f"{key}_max")
        if limit is None:
            continue
        value = figures[key]
        worst = max(worst, float("inf") if value is None else value / limit)
    return worst, figures


def sweep(d: Design, exe: Path, runs: int, seed: int | None = None, progress=None) -> SweepResult:
    seed = d.spec.simulation.uncertainty.seed if seed is None else seed
    rng = np.random.default_rng(seed)
    plants = [draw(d, rng) for _ in range(runs)]        # drawn up front: the same seed, the same runs

    def one(i: int):
        result = run_sim(d, exe, plant=_to_sim(d, plants[i]), tag=f".sweep{i}")
        return score(d, result)

    results = []
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        for item in pool.map(one, range(runs)):
            results.append(item)
            if progress:
                progress(1)
    scores = [s for s, _ in results]
    worst = int(np.argmax(scores)) if scores else 0
    return SweepResult(runs, sum(s <= 1.0 for s in scores), seed, scores[worst] if scores else 0.0,
                       plants[worst] if plants else {}, results[worst][1] if results else {})


def plant_yaml(d: Design, plant: dict) -> str:
    """A plant as the `simulation.plant` block to paste into the spec to replay it."""
    fmt = lambda v: f"[{', '.join(f'{x:.6g}' for x in v)}]" if isinstance(v, list) else f"{v:.6g}"  # noqa: E731
    lines = ["plant:"] + [f"  {k}: {fmt(plant[k])}" for k in ("inertia_scale", "viscous", "coulomb",
                                                               "coupling_stiffness", "load")]
    step = d.spec.simulation.plant.step_disturbance
    if step is not None:
        lines.append(f"  step_disturbance: {{at: {step.at:g}, torque: {fmt(plant['step_torque'])}}}")
    return "\n".join(lines)
