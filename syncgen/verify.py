"""`syncgen verify`: every check with its figure, threshold and verdict.

Checks, in order: static (conditioning, alpha's distance from a singular Omega, observer
discretization and separation), compiled (strict C99 with the system compiler; the C step equal
to the CasADi function on random inputs), simulated (the validation simulation against the
spec's `acceptance`).
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from . import ccontroller, codegen
from .design import COND_WARN, Design, design
from .simulate import compile_sim, run_sim
from .spec import Mode, Spec
from .toolchain import CompileError, find_cc

DISCRETIZATION_MAX = 0.5      # l Ts: the observer pole exp(-l Ts) must be well inside the unit circle
SEPARATION_MIN = 2.0          # observer gain / fastest loop gain (C or K)
ALPHA_MARGIN_MIN = 2.0        # alpha may grow by this factor before Omega turns singular
EQUIVALENCE_TOL = {"double": 1e-12, "float": 1e-4}
EQUIVALENCE_SAMPLES = 200


@dataclass(frozen=True)
class Check:
    name: str
    value: float | str | None
    threshold: str
    passed: bool
    path: str = ""           # the spec key it concerns
    detail: str = ""


@dataclass(frozen=True)
class Report:
    spec: str
    checks: tuple[Check, ...]
    elapsed: float

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def as_dict(self) -> dict:
        return {"spec": self.spec, "passed": self.passed, "elapsed_s": round(self.elapsed, 3),
                "checks": [asdict(c) for c in self.checks]}

    def text(self) -> str:
        rows = []
        for c in self.checks:
            value = c.value if isinstance(c.value, str) or c.value is None else f"{c.value:.4g}"
            rows.append(f"{'PASS' if c.passed else 'FAIL'}  {c.name:<34} {value!s:>12}  {c.threshold:<16}"
                        f"{'  [' + c.path + ']' if c.path else ''}{'  ' + c.detail if c.detail else ''}")
        verdict = "all checks passed" if self.passed else \
            f"{sum(not c.passed for c in self.checks)} of {len(self.checks)} checks FAILED"
        return "\n".join([f"syncgen verify {self.spec}"] + rows + [f"{verdict} ({self.elapsed:.1f} s)"])


def _static(d: Design) -> list[Check]:
    spec = d.spec
    out = []
    for r in d.regularity:
        label = r.label.split(" ")[0]
        out.append(Check(f"conditioning.{label}", r.cond, f"<= {COND_WARN:g}", r.cond <= COND_WARN, r.path,
                         f"rank {r.rank}/{r.n}, singular values {r.sigma_min:.3g}..{r.sigma_max:.3g}"))
    if spec.coupling.mode is Mode.COUPLED_ERROR:
        near = min(d.omega_singular_scales) if d.omega_singular_scales else math.inf
        detail = ("no alpha > 0 makes Omega singular" if math.isinf(near)
                  else f"Omega is singular at {near:.4g} x alpha")
        out.append(Check("alpha.singularity_margin", near if math.isfinite(near) else "none",
                         f">= {ALPHA_MARGIN_MIN:g}", near >= ALPHA_MARGIN_MIN, "coupling.alpha", detail))
    ts = spec.sample_time
    loops = [("control", spec.control)] + ([("control.sync", spec.sync)] if spec.sync else [])
    gains = [("disturbance_observer", "disturbance_observer.gain", max(spec.dob_gain))] if spec.dob_gain else []
    gains += [(p, f"{p}.observer_gain", max(loop.observer_gain)) for p, loop in loops]
    for label, path, l in gains:
        out.append(Check(f"discretization.{label}", l * ts, f"l Ts <= {DISCRETIZATION_MAX:g}",
                         l * ts <= DISCRETIZATION_MAX, path,
                         f"observer pole exp(-l Ts) = {math.exp(-l * ts):.4f}"))
    for path, loop in loops:
        fastest = max(max(loop.C), max(loop.law.gain) if loop.law.type.value == "linear" else 0.0)
        observers = [min(loop.observer_gain)] + ([min(spec.dob_gain)] if spec.dob_gain else [])
        ratio = min(observers) / fastest
        out.append(Check(f"separation.{path}", ratio, f">= {SEPARATION_MIN:g}", ratio >= SEPARATION_MIN,
                         f"{path}.observer_gain", "slowest observer gain / fastest loop gain (C, K)"))
    return out


def _equivalence(d: Design, build_dir: Path, seed: int = 1) -> Check:
    """The compiled C step against the CasADi function on random states and inputs."""
    ctl = ccontroller.load(build_dir)
    rng = np.random.default_rng(seed)
    n, nx = d.spec.n, d.n_states
    worst = 0.0
    for _ in range(EQUIVALENCE_SAMPLES):
        x = rng.normal(0, 10, nx)
        started = rng.integers(0, 2, nx).astype(float)
        en = (rng.random(n) < 0.85).astype(float)
        q, dq, ref, dref = (rng.normal(0, s, n) for s in (2.0, 5.0, 2.0, 5.0))
        if d.spec.real == "float":
            x, q, dq, ref, dref = (v.astype(np.float32).astype(float) for v in (x, q, dq, ref, dref))
        ctl.set_state(x, started, en)
        status, tau_c = ctl.step(q, dq, ref, dref)
        xn_c = ctl.get_state()["x"]
        tau_ref, xn_ref = (np.array(v).ravel() for v in d.step(x, started, en, q, dq, ref, dref))
        got = np.concatenate([tau_c, xn_c]).astype(float)
        want = np.concatenate([tau_ref, xn_ref])
        scale = np.maximum(np.abs(want), 1.0)
        worst = max(worst, float(np.max(np.abs(got - want) / scale)) if status == 0 else math.inf)
    tol = EQUIVALENCE_TOL[d.spec.real]
    return Check("equivalence.c_vs_casadi", worst, f"<= {tol:g}", worst <= tol, "",
                 f"worst relative difference over {EQUIVALENCE_SAMPLES} random states and inputs")


def _simulated(d: Design, result) -> list[Check]:
    spec, acc, m = d.spec, d.spec.acceptance, result.metrics
    out = [Check("simulation.finite", "yes" if result.summary["finite"] else "no", "finite", result.summary["finite"]),
           Check("simulation.rejected_steps", result.summary["rejected_steps"], "== 0",
                 result.summary["rejected_steps"] == 0)]
    for k, ax in enumerate(spec.axes):
        if ax.torque_limit is not None:
            peak = m.max_abs_tau[k]
            out.append(Check(f"simulation.torque_limit.{ax.name}", peak, f"<= {ax.torque_limit:g}",
                             peak <= ax.torque_limit * (1 + 1e-6), f"axes[{k}].torque_limit"))
    for key, figure in (("settling_time_max", "settling_time"), ("steady_state_error_max", "steady_state_error"),
                        ("peak_error_max", "peak_error")):
        limit = getattr(acc, key)
        if limit is None:
            continue
        for a in m.axes:
            value = getattr(a, figure)
            ok = value is not None and value <= limit
            out.append(Check(f"acceptance.{figure}.{a.name}", value if value is not None else "none",
                             f"<= {limit:g}", ok, f"acceptance.{key}"))
    if acc.sync_error_max is not None:
        out.append(Check("acceptance.sync_error", m.sync_error, f"<= {acc.sync_error_max:g}",
                         m.sync_error <= acc.sync_error_max, "acceptance.sync_error_max"))
    return out


def verify(spec: Spec, sweep: int = 0, cc: str | None = None) -> Report:
    """Run every check on `spec`. Raises SpecError for an invalid spec, EnvironmentProblem without a compiler."""
    t0 = time.perf_counter()
    d = design(spec)
    checks = _static(d)
    cc = cc or find_cc()
    with tempfile.TemporaryDirectory(prefix="syncgen-verify-") as tmp:
        tmp = Path(tmp)
        try:
            exe = compile_sim(d, tmp, codegen.render(d), cc=cc)
        except CompileError as exc:
            checks.append(Check("compile.strict_c99", "errors", "no warning", False, "", exc.output[:2000]))
            return Report(spec.source, tuple(checks), time.perf_counter() - t0)
        checks.append(Check("compile.strict_c99", "clean", "no warning", True, "",
                            f"{cc} -std=c99 -Wall -Wextra -Wpedantic -Werror"))
        checks.append(_equivalence(d, tmp))
        checks += _simulated(d, run_sim(d, exe))
    return Report(spec.source, tuple(checks), time.perf_counter() - t0)
