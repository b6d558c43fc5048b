"""Monte Carlo robustness sweep: the compiled validation simulation over the plant's uncertainty and,
where the spec has a `sweep` section, over its gains.

Each run draws every uncertain plant parameter uniformly from its range in the spec's
`simulation.uncertainty` (per axis independently) and every gain factor of `sweep.gains`
log-uniformly from its range, runs the simulation and judges it against `acceptance`. The worst run
is reported as a `simulation.plant` block (and the gains) that replays it.

Reproducibility: every run's plant and gains are drawn up front, on the client, from the seed
(the plants from `numpy.random.default_rng(seed)` in run order, exactly as before gain ranges
existed; the gains from a second stream, `SeedSequence(seed).spawn(2)[1]`, so adding gains leaves
a seed's plants unchanged). A run is then a pure function of (spec, plant, gains): the local thread
pool and a Dask cluster (sweepdask.py) give bit-identical scores for the same seed.

Where the runs happen: without a scheduler, in a thread pool over this machine's cores (each run
is a subprocess, so threads overlap fully): on the 2-core dev machine a 200-run sweep took 13.4 s
there against 13.9 s on a running two-worker Dask cluster, plus 0.5 s to start a local one
(benchmarks/sweep_dask.py), so no local cluster is started. With one, on that Dask cluster's workers (sweepdask.py). A run with
gains is a design point of its own: designed and compiled where it runs (sweepgain.py).
"""

from __future__ import annotations

import functools
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..spec.sensors import default_velocity_error
from ..synthesis.law import Design, design
from ..spec.model import Spec
from . import supervision
from .simulate import plant_values, run_sim, traceless

PER_AXIS = ("inertia_scale", "viscous", "coulomb", "load", "step_torque")


@dataclass(frozen=True)
class SweepResult:
    """What `verify --sweep N` found. Per-run tuples are in run order (run i is the i-th draw of the seed)."""
    runs: int                     # number of runs
    passed: int                   # runs with score <= 1
    seed: int                     # the seed the runs were drawn from
    worst_score: float            # largest figure / limit over the acceptance criteria (> 1: failed; inf: not finite)
    worst_plant: dict             # the worst run's plant, in spec keys (replayable, plant_yaml)
    worst_figures: dict           # its figures: settling_time, steady_state_error, sync_error, peak_error (or error)
    worst_gains: dict = None      # its gain factors {gain key: factor} ({} without a `sweep` section)
    scores: tuple = ()            # every run's score
    figures: tuple = ()           # every run's figures (as worst_figures)
    plants: tuple = ()            # every run's plant (spec keys)
    gains: tuple = ()             # every run's gain factors
    backend: str = "local"        # "local (threads: k)" or "dask <address> (workers: w, threads: k)"
    batch: int = 1                # runs per task
    threads: int = 1              # worker threads the runs were spread over
    elapsed: float = 0.0          # s, wall time of the runs (with the engine's connection and shipping)
    busy: float = 0.0             # s, the runs' own time, summed over runs

    @property
    def pass_rate(self) -> float:
        return self.passed / self.runs if self.runs else 1.0

    @property
    def overhead(self) -> float:
        """s: the wall time not spent in runs on a busy thread (engine, shipping, imbalance)."""
        return max(0.0, self.elapsed - self.busy / max(1, self.threads))


def draw(d: Design, rng: np.random.Generator) -> dict:
    """One plant, in spec keys (inertia_scale, viscous, coulomb, coupling_stiffness, load, step_torque)."""
    spec = d.spec
    base = nominal_plant(spec)
    for name, lo, hi in spec.simulation.uncertainty.ranges:
        if name in PER_AXIS:
            base[name] = [float(v) for v in rng.uniform(lo, hi, spec.n)]
        else:
            base[name] = float(rng.uniform(lo, hi))
    return base


def nominal_plant(spec: Spec) -> dict:
    """The spec's `simulation.plant`, in the keys of `draw`."""
    p = spec.simulation.plant
    return {"inertia_scale": list(p.inertia_scale), "viscous": list(p.viscous), "coulomb": list(p.coulomb),
            "load": list(p.load), "step_torque": list(p.step_disturbance.torque if p.step_disturbance else
                                                     [0.0] * spec.n),
            "coupling_stiffness": p.coupling_stiffness}


def draw_gains(spec: Spec, rng: np.random.Generator) -> dict:
    """One design point: a factor per gain of `sweep.gains`, log-uniform in its range."""
    if spec.sweep is None:
        return {}
    return {key: float(np.exp(rng.uniform(np.log(lo), np.log(hi)))) for key, lo, hi in spec.sweep.gains}


def plan(d: Design, runs: int, seed: int) -> tuple[list[dict], list[dict]]:
    """Every run's plant and gains, drawn up front: the same seed, the same runs, on every backend."""
    rng = np.random.default_rng(seed)
    plants = [draw(d, rng) for _ in range(runs)]
    gain_rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[1])
    return plants, [draw_gains(d.spec, gain_rng) for _ in range(runs)]


def _to_sim(d: Design, plant: dict) -> dict:
    values = plant_values(d)
    values["inertia"] = [ax.inertia * s for ax, s in zip(d.spec.axes, plant["inertia_scale"])]
    for key in ("viscous", "coulomb", "load", "step_torque"):
        values[key] = plant[key]
    values["spring"] = [plant["coupling_stiffness"]]
    return values


def score(d: Design, result) -> tuple[float, dict]:
    """The largest figure / limit over the acceptance criteria (inf when the run is not finite), as verify
    judges them: the error figures, the recovery after an event, the share of the last second at the torque
    limit, with sensors the quantization ripple and the velocity estimate's error and, with supervision,
    whether the supervisor stayed quiet in a run without a fault event (a trip or a sync-effort warning is
    an infinite ratio) and, after a fault event, the trip time and the time to rest. The peak torque is
    not among them: the step saturates to it by construction."""
    spec, acc, m, summary = d.spec, d.spec.acceptance, result.metrics, result.summary
    figures = {"steady_state_error": max(a.steady_state_error for a in m.axes), "sync_error": m.sync_error}
    settling = [a.settling_time for a in m.axes]
    figures["settling_time"] = None if None in settling else max(settling)
    peaks = [a.peak_error for a in m.axes if a.peak_error is not None]
    figures["peak_error"] = max(peaks) if peaks else None
    recovery = [a.recovery_time for a in m.axes]
    figures["recovery_time"] = None if None in recovery else max(recovery)
    limited = [k for k, ax in enumerate(spec.axes) if ax.torque_limit is not None]
    ratios = {}        # figure -> its ratio to its limit (figures that are fractions of a per-axis limit)
    if limited:
        figures["saturation"] = max(summary["saturated_fraction"][k] for k in limited)
        ratios["saturation"] = figures["saturation"] / acc.saturation_max if acc.saturation_max else \
            (float("inf") if figures["saturation"] > 0 else 0.0)
    if spec.sensors is not None:
        pp = [summary["tau_ripple_pp"][k] for k in limited]
        allowed = [acc.torque_ripple_max * spec.axes[k].torque_limit for k in limited]
        ratios["torque_ripple"] = max((float("inf") if v is None else v / lim for v, lim in zip(pp, allowed)),
                                      default=0.0)
        figures["torque_ripple_of_limit"] = ratios["torque_ripple"] * acc.torque_ripple_max if limited else None
        verr = summary["velocity_error_rms"]
        limits = [acc.velocity_error_max if acc.velocity_error_max is not None
                  else default_velocity_error(spec.sensors, spec.sample_time, k) for k in range(spec.n)]
        ratios["velocity_error"] = max(float("inf") if v is None else v / lim for v, lim in zip(verr, limits))
        figures["velocity_error"] = max((v for v in verr if v is not None), default=None)
    if spec.supervision is not None:
        f = supervision.figures(spec, summary)
        figures["trip_time"] = f.trip_time
        if f.first_fault is None:
            ratios["supervision"] = float("inf") if f.trip_time is not None or f.effort_warning is not None else 0.0
        else:
            ratios["supervision"] = max(
                float("inf") if f.delay is None or f.delay < 0 else f.delay / acc.trip_time_max,
                (float("inf") if f.to_rest is None else f.to_rest / acc.rest_time_max)
                if spec.supervision.action == "brake" and f.trip_time is not None else 0.0)
    if not summary["finite"] or summary["rejected_steps"]:
        return float("inf"), figures
    worst = max(ratios.values(), default=0.0)
    halted = supervision.stopped(spec, summary) is not None     # braked as its fault event asked
    for key in ("settling_time", "steady_state_error", "sync_error", "peak_error", "recovery_time"):
        if halted and key in ("settling_time", "steady_state_error", "sync_error"):
            continue
        limit = getattr(acc, f"{key}_max")
        if limit is None or (key == "recovery_time" and not any(ev.tracking for ev in spec.simulation.events)):
            continue
        value = figures[key]
        worst = max(worst, float("inf") if value is None else value / limit)
    return worst, figures


@functools.lru_cache(maxsize=8)
def design_of(spec: Spec) -> Design:
    """The design of `spec`, once per process (a worker runs many batches of one spec)."""
    return design(spec)


def evaluate(spec: Spec, items, exe: Path | None, cc: str | None = None) -> list[tuple]:
    """Run `items` [(index, plant, gains)] one after another: [(index, score, figures, seconds)].
    A run without gains uses the compiled simulation `exe`; one with gains is its own design point."""
    from .sweepgain import run_point
    out = []
    for i, plant, gains in items:
        t0 = time.perf_counter()
        if gains:
            s, figures = run_point(spec, plant, gains, cc=cc, tag=f".sweep{i}")
        else:
            d = design_of(spec)
            s, figures = score(d, run_sim(d, exe, plant=_to_sim(d, plant), tag=f".sweep{i}", trace=not traceless(d)))
        out.append((i, s, figures, time.perf_counter() - t0))
    return out


def run_local(spec: Spec, items: list, exe: Path | None, progress=None, cc: str | None = None) -> tuple[list, int]:
    """`evaluate` over a thread pool of this machine's cores, one run per task: (results, threads)."""
    threads = os.cpu_count() or 1
    results = []
    with ThreadPoolExecutor(max_workers=threads) as pool:
        for item in pool.map(lambda it: evaluate(spec, [it], exe, cc)[0], items):
            results.append(item)
            if progress:
                progress(1)
    return results, threads


def sweep(d: Design, exe: Path | None, runs: int, seed: int | None = None, progress=None,
          scheduler: str | None = None, cc: str | None = None) -> SweepResult:
    """`runs` Monte Carlo runs of design `d` (compiled simulation `exe`); on the Dask scheduler at
    `scheduler` (an address or a scheduler file) if given, else locally. Raises EnvironmentProblem
    when the scheduler cannot be reached or has no workers."""
    seed = d.spec.simulation.uncertainty.seed if seed is None else seed
    plants, gains = plan(d, runs, seed)
    items = list(zip(range(runs), plants, gains))
    t0 = time.perf_counter()
    if scheduler:
        from . import sweepdask
        results, batch, threads, backend = sweepdask.run(d.spec, items, exe, scheduler, progress=progress)
    else:
        results, threads = run_local(d.spec, items, exe, progress=progress, cc=cc)
        batch, backend = 1, f"local (threads: {threads})"
    elapsed = time.perf_counter() - t0
    return summarize(runs, seed, plants, gains, results, backend=backend, batch=batch, threads=threads,
                     elapsed=elapsed)


def summarize(runs: int, seed: int, plants: list, gains: list, results: list, **engine) -> SweepResult:
    results = sorted(results, key=lambda r: r[0])
    scores = tuple(r[1] for r in results)
    worst = int(np.argmax(scores)) if scores else 0
    return SweepResult(runs, sum(s <= 1.0 for s in scores), seed, scores[worst] if scores else 0.0,
                       plants[worst] if plants else {}, results[worst][2] if results else {},
                       gains[worst] if gains else {}, scores, tuple(r[2] for r in results), tuple(plants),
                       tuple(gains),
                       busy=sum(r[3] for r in results), **engine)


def plant_yaml(d: Design, plant: dict) -> str:
    """A plant as the `simulation.plant` block to paste into the spec to replay it."""
    fmt = lambda v: f"[{', '.join(f'{x:.6g}' for x in v)}]" if isinstance(v, list) else f"{v:.6g}"  # noqa: E731
    lines = ["plant:"] + [f"  {k}: {fmt(plant[k])}" for k in ("inertia_scale", "viscous", "coulomb",
                                                               "coupling_stiffness", "load")]
    step = d.spec.simulation.plant.step_disturbance
    if step is not None:
        lines.append(f"  step_disturbance: {{at: {step.at:g}, torque: {fmt(plant['step_torque'])}}}")
    return "\n".join(lines)
