"""verify's figures for a validation plant with rigid-body dynamics (`simulation.plant.dynamics`): the mass
matrix over the domain, what the disturbance compensation rejects, and how the run goes without it.

The design sees each axis as its nominal inertia a_k (the diagonal A_n): the disturbance observer and the
loop's equivalent-control observer estimate everything else. Per axis the torque they take away is

    d = tau - a q'' = (M(q) - A_n) q'' + C(q, dq) dq + g(q) + friction,

read from the trace (q'' by differences of dq between the recorded samples), with its parts from the
CasADi model. To show what the compensation is worth, the spec is simulated twice more: without the DOB,
and without any disturbance estimate (no DOB and the loop observers' gain at OFF_GAIN, so that their
estimate stays at zero). Info checks: they describe the plant and the design, they judge nothing (the
acceptance checks judge the run itself)."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from ..spec.model import STEADY_WINDOW, Spec
from ..synthesis import dynamics as _dynamics, taskspace
from ..synthesis.law import Design, design
from . import twomass
from .result import Check
from .simulate import simulate

OFF_GAIN = 1e-9      # rad/s: an equivalent-control observer this slow keeps its estimate at zero


@functools.lru_cache(maxsize=8)
def linearized(spec: Spec) -> twomass.SampledPlant:
    """The arm's plant linearized about rest at the operating point, M(q0) dq'' + K0 dq = dtau (K0 = dg/dq, the
    gravity's stiffness), sampled exactly under the held torque: the plant the certificate and the margins
    analyse besides the nominal diagonal one. Once per spec (margins.plants is asked for it by the certificate,
    the margins, the resonance checks and every candidate tune screens)."""
    n = spec.n
    model = _dynamics.build(spec.simulation.plant.dynamics, [ax.name for ax in spec.axes])
    M0, K0 = _dynamics.linearization(model, taskspace.operating_point(spec))
    M_inv = np.linalg.inv(M0)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-M_inv @ K0, np.zeros((n, n))]])
    B = np.vstack([np.zeros((n, n)), M_inv])
    eye, zero = np.eye(n), np.zeros((n, n))
    return twomass.sampled_lti(A, B, np.hstack([eye, zero]), np.hstack([zero, eye]), np.vstack([eye, zero]),
                               ["plant.q"] * n + ["plant.w"] * n, spec.sample_time)


def without_dob(spec: Spec) -> Spec:
    return dataclasses.replace(spec, dob_gain=None)


def without_compensation(spec: Spec) -> Spec:
    """No disturbance observer, and the loops' equivalent-control observers switched off."""
    off = lambda loop: None if loop is None else dataclasses.replace(   # noqa: E731
        loop, observer_gain=(OFF_GAIN,) * len(loop.observer_gain))
    return dataclasses.replace(spec, dob_gain=None, control=off(spec.control), sync=off(spec.sync))


def _parts(d: Design, trace) -> dict[str, np.ndarray]:
    """Per recorded sample (m, n): the rejected torque and its parts."""
    model = d.dynamics.model
    a = np.array([ax.inertia for ax in d.spec.axes])
    acc = np.gradient(trace.dq, trace.t, axis=0)
    m, n = len(trace.t), d.spec.n
    M, cdq, g = (np.array(v) for v in model.function.map(m)(trace.q.T, trace.dq.T))
    M = M.reshape(n, m, n).transpose(1, 0, 2)        # the map lays the m matrices side by side: (n, m n)
    inertia = np.einsum("mij,mj->mi", M, acc) - a * acc
    return {"total": trace.tau - a * acc, "gravity": g.T, "coriolis": cdq.T, "inertia": inertia}


def _steady(result) -> float:
    return max(ax.steady_state_error for ax in result.metrics.axes)


def dynamics_checks(d: Design, result, cc: str | None = None) -> list[Check]:
    """The mass matrix's figures, the rejected torque per axis, and the steady-state error without the DOB
    and without any disturbance estimate (two more simulations). [] without simulation.plant.dynamics."""
    if d.dynamics is None:
        return []
    spec, chk = d.spec, d.dynamics.check
    where = ", ".join(f"{ax.name} = {v:.4g}" for ax, v in zip(spec.axes, chk.eig_min_at))
    out = [Check("dynamics.mass_matrix", chk.eig_min, "info", True, "simulation.plant.dynamics.mass_matrix",
                 f"the smallest eigenvalue of M(q) over task.domain ({chk.grid_points} grid points and a local "
                 f"search), at {where}; the largest condition number {chk.cond_max:.3g}; symmetry "
                 f"{chk.symmetry}")]
    last = result.trace.t >= result.trace.t[-1] - STEADY_WINDOW       # after the transient, as the errors
    peak = {k: np.max(np.abs(v[last]), axis=0) for k, v in _parts(d, result.trace).items()}
    for k, ax in enumerate(spec.axes):
        u = ax.effort_unit
        out.append(Check(f"dynamics.rejected.{ax.name}", float(peak["total"][k]), "info", True,
                         "disturbance_observer",
                         f"the largest torque the disturbance compensation takes away on {ax.name} over the last "
                         f"second, tau - a q'' with a = {ax.inertia:g} (the nominal diagonal inertia; friction "
                         f"included), in {u}; of it gravity g(q) up to {peak['gravity'][k]:.3g} {u}, Coriolis and "
                         f"centrifugal C(q, dq) dq up to {peak['coriolis'][k]:.3g} {u}, the inertia error "
                         f"(M(q) - A_n) q'' up to {peak['inertia'][k]:.3g} {u}"))
    ours = _steady(result)
    unit = result.metrics.axes[0].unit
    for name, variant, what in (("without_dob", without_dob, "without the disturbance observer (the loops' "
                                 "equivalent-control observers still estimate the disturbance)"),
                                ("without_compensation", without_compensation, "without any disturbance "
                                 f"estimate (no DOB, the loops' observers at {OFF_GAIN:g} rad/s)")):
        if name == "without_dob" and spec.dob_gain is None:
            continue
        other = simulate(design(variant(spec)), cc=cc)
        figure = _steady(other) if other.summary["finite"] else float("inf")
        ratio = figure / ours if ours > 0 else float("inf")
        rejected = other.summary["rejected_steps"]
        left = f"; the arm left the domain: {rejected} steps refused by the controller" if rejected else ""
        out.append(Check(f"dynamics.{name}", figure, "info", True, "disturbance_observer",
                         f"the steady-state error {what}: {figure:.3g} {unit}, {ratio:.3g}x this design's "
                         f"{ours:.3g} {unit} (the largest over the coordinates, the last second){left}"))
    return out
