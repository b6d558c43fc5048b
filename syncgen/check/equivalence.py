"""verify's equivalence checks: the compiled C step against the CasADi function, on random states and inputs
and along a closed-loop trajectory; with sensors also <name>_step_counts against the count path.

Each output must lie within its rounding-error bound in the spec's real type, propagated through the
design's graph (roundoff.py): a fixed relative tolerance cannot serve, since the observers' states and
the synchronization errors are small differences of large terms.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..synthesis.law import Design
from ..toolchain import ccontroller
from ..toolchain.cc import find_cc
from . import roundoff
from .result import Check

EQUIVALENCE_SAMPLES = 200
TRAJECTORY_STEPS = 3000


def _function(d: Design, counts: bool):
    """What the C step is compared with: the step or the count path, supervised when the spec says so (its
    inputs then end with the flags, the sync-effort timer and the counts moved; its outputs with the next
    flags and timer)."""
    if d.supervised is not None:
        return d.supervised_counts if counts else d.supervised
    return d.step_counts if counts else d.step


def _calm(d: Design, rng) -> bool:
    """Whether this draw keeps the supervisor quiet (half the draws of a supervised design): no flag set,
    errors and count moves within the limits; the other half trip it, or find it tripped."""
    return d.supervisor is not None and bool(rng.random() < 0.5)


def _supervision_rows(d: Design, ctl, rng, moved, calm: bool) -> tuple:
    """Random supervisor flags and timer written into the C state, as extra inputs (flags, timer, moved)."""
    if d.supervisor is None:
        return ()
    flags = np.zeros(d.supervisor.n_flags) if calm else (rng.random(d.supervisor.n_flags) < 0.2).astype(float)
    effort = d.spec.supervision.sync_effort
    timer = np.array([rng.uniform(0, 1.2 * effort.time) if effort else 0.0])
    if d.spec.real == "float":
        timer = timer.astype(np.float32).astype(float)
    st = ctl.get_state()
    ctl.set_state(st["x"], st["started"], st["enabled"], flags, timer)
    return flags, timer, np.asarray(moved, dtype=float)


def _calm_reference(d: Design, rng, q, ref):
    """A reference within half the following-error limit of q (the supervisor quiet), else `ref`."""
    sup = d.spec.supervision
    if sup is None or sup.following_error is None or d.is_task:
        return ref
    limit = 0.5 * np.array(sup.following_error)
    if sup.sync_error is not None:
        limit = np.minimum(limit, 0.25 * sup.sync_error)
    return q + rng.uniform(-1, 1, d.spec.n) * limit


def _outputs(d: Design, tau, st: dict, counts: bool) -> np.ndarray:
    """The C step's outputs in the compared function's order, from its torque and new state."""
    x = st["x"] if counts else st["x"][:d.n_law_states]
    extra = [st["flags"], st["effort_time"]] if d.supervisor is not None else []
    return np.concatenate([tau, x, *extra])


def _ok(d: Design, status: int) -> bool:
    """A step the compared function describes: computed (0), or a latched fault's safe output (3)."""
    return status == 0 or (d.supervisor is not None and status == 3)


def _against_bound(d: Design, rows: list[tuple], got: list[np.ndarray], ok: list[bool],
                   counts: bool = False) -> tuple[float, float]:
    """The C step's outputs `got` against the design's function (`_function`) at the same inputs `rows`:
    (worst difference / its rounding-error bound, largest difference relative to max(|value|, 1)). A step
    that refused its inputs (ok False) is an infinite difference."""
    fun = _function(d, counts)
    args = [np.array([r[j] for r in rows], dtype=float) for j in range(len(rows[0]))]
    _, bounds = roundoff.bounds(fun, args, d.spec.real)
    bound = np.hstack(bounds)
    want = np.hstack([np.array(v).T for v in fun.map(len(rows))(*[a.T for a in args])])  # CasADi's values
    refused = ~np.array(ok)[:, None]
    diff = np.where(refused, np.inf, np.abs(np.array(got, dtype=float) - want))
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(diff == 0, 0.0, diff / bound)
    ratio = np.where(refused, np.inf, ratio)
    return float(np.max(ratio)), float(np.max(diff / np.maximum(np.abs(want), 1.0)))


def _equivalence_check(name: str, d: Design, rows, got, ok, what: str, counts: bool = False) -> Check:
    worst, rel = _against_bound(d, rows, got, ok, counts)
    return Check(name, worst, "<= 1", worst <= 1.0, "",
                 f"worst difference / its {d.spec.real} rounding-error bound over {what} (largest relative "
                 f"difference {rel:.2g})")


def _trajectory_equivalence(d: Design, ctl) -> Check:
    """The C step against the CasADi function along a closed-loop trajectory (exact nominal plant)."""
    spec = d.spec
    n, ts = spec.n, spec.sample_time
    a = np.array([ax.inertia for ax in spec.axes])
    r = spec.simulation.reference
    ref = (np.array(r.offset) + np.array(r.value) * np.sin(np.array(r.phase))) if r.type == "sine" \
        else np.array(r.value)
    ctl.init()
    q, w = np.array(spec.simulation.initial_position or [0.0] * n, dtype=float), np.zeros(n)
    sup = spec.supervision
    # start off the reference (within the supervisor's limits: the trajectory is the law's, the random
    # draws cover the faults)
    offset = 0.1 if sup is None or sup.following_error is None else 0.5 * min(sup.following_error)
    ref = np.where(np.abs(ref - np.array(d.h(q)).ravel()) < 1e-3, ref + offset, ref)
    rows, got, ok = [], [], []
    as_c = lambda v: np.asarray(v, dtype=ctl.dtype)     # noqa: E731  what the C step receives (exact in its type)
    nl = d.n_law_states
    for _ in range(TRAJECTORY_STEPS):
        st = ctl.get_state()
        sup_in = (st["flags"], st["effort_time"]) if d.supervisor is not None else ()
        if d.step_counts is None:
            status, tau = ctl.step(q, w, ref, np.zeros(n))
            rows.append((st["x"][:nl], st["started"][:nl], st["enabled"], as_c(q), as_c(w), as_c(ref), np.zeros(n))
                        + (sup_in + (np.zeros(n),) if sup_in else ()))
            got.append(_outputs(d, tau, ctl.get_state(), counts=False))
        else:                             # the count path, fed the encoder's counts of q
            counts = np.floor(q * np.array(spec.sensors.counts_per_unit) + 0.5).astype(np.int64)
            y, dy, moved = _count_inputs(d, st, counts)
            status, tau = ctl.step_counts(counts, ref, np.zeros(n))
            rows.append((st["x"], st["started"], st["enabled"], y, dy, as_c(ref), np.zeros(n))
                        + (sup_in + (moved,) if sup_in else ()))
            got.append(_outputs(d, tau, ctl.get_state(), counts=True))
        ok.append(_ok(d, status))
        acc = tau.astype(float) / a
        q, w = q + ts * w + 0.5 * ts * ts * acc, w + ts * acc
        if spec.real == "float":
            q, w = q.astype(np.float32).astype(float), w.astype(np.float32).astype(float)
    return _equivalence_check("equivalence.trajectory", d, rows, got, ok,
                              f"{TRAJECTORY_STEPS} closed-loop steps from rest"
                              + (" through step_counts, fed the encoder's counts" if d.step_counts is not None else ""),
                              counts=d.step_counts is not None)


def _count_inputs(d: Design, st: dict, counts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The y, dy and counts moved that <name>_step_counts computes from `counts` in state `st`, in its real
    type (the modular difference, direction, travel and home as controller_counts.c.j2 does them)."""
    sn, real = d.spec.sensors, np.float32 if d.spec.real == "float" else np.float64
    y, dy, mv = np.zeros(d.spec.n), np.zeros(d.spec.n), np.zeros(d.spec.n)
    for i in range(d.spec.n):
        mask, half = (1 << sn.counter_bits[i]) - 1, 1 << (sn.counter_bits[i] - 1)
        c, last = int(counts[i]) % (1 << 32), int(st["counts"][i])
        u = ((c - last) if sn.direction[i] > 0 else (last - c)) & mask
        moved = (u if u < half else -(mask - u) - 1) if st["counting"] else 0
        count = real(1.0 / sn.counts_per_unit[i])
        dy[i] = real(moved) * count
        mv[i] = real(moved)
        hi, lo = divmod(int(st["travel"][i]) + moved, 1 << 24)      # the two words the C keeps
        words = real(real(real(hi) * real(1 << 24)) + real(lo))
        y[i] = real(real(st["home"][i]) + real(words * count))
    return y, dy, mv


def _random_state(d: Design, rng) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A random controller state (x, started, enabled) as the checks draw it, x in the real type."""
    x = rng.normal(0, 10, d.n_states)
    started = rng.integers(0, 2, d.n_states).astype(float)
    en = (rng.random(d.spec.n) < 0.85).astype(float)
    return (x.astype(np.float32).astype(float) if d.spec.real == "float" else x), started, en


def equivalence(d: Design, build_dir: Path, seed: int = 1) -> list[Check]:
    """The compiled C step against the CasADi function on random states and inputs."""
    ctl = ccontroller.load(build_dir, cc=find_cc())
    rng = np.random.default_rng(seed)
    n = d.spec.n
    rows, got, ok = [], [], []
    for _ in range(EQUIVALENCE_SAMPLES):
        x, started, en = _random_state(d, rng)
        q, dq, ref, dref = (rng.normal(0, s, n) for s in (2.0, 5.0, 2.0, 5.0))
        if d.is_task:      # inside the domain, where the step computes (elsewhere it returns status 2)
            q = np.array([rng.uniform(lo, hi) if np.isfinite(lo) and np.isfinite(hi) else v
                          for (lo, hi), v in zip(d.spec.task.domain, q)])
        ctl.set_state(x, started, en)
        calm = _calm(d, rng)
        sup_in = _supervision_rows(d, ctl, rng, np.zeros(n), calm)
        if calm:
            ref = _calm_reference(d, rng, q, ref)
        if d.spec.real == "float":
            q, dq, ref, dref = (v.astype(np.float32).astype(float) for v in (q, dq, ref, dref))
        status, tau_c = ctl.step(q, dq, ref, dref)
        nl = d.n_law_states
        rows.append((x[:nl], started[:nl], en, q, dq, ref, dref) + sup_in)
        got.append(_outputs(d, tau_c, ctl.get_state(), counts=False))
        ok.append(_ok(d, status))
    out = [_equivalence_check("equivalence.random_inputs", d, rows, got, ok,
                              f"{EQUIVALENCE_SAMPLES} random states and inputs")]
    if d.step_counts is not None:
        out.append(_random_counts(d, ctl, rng))
    return out + [_trajectory_equivalence(d, ctl)]


def _random_counts(d: Design, ctl, rng) -> Check:
    """step_counts against the CasADi count path on random states, counter values and moves (wrapping)."""
    n = d.spec.n
    rows, got, ok = [], [], []
    for _ in range(EQUIVALENCE_SAMPLES):
        x, started, en = _random_state(d, rng)
        ref, dref = rng.normal(0, 2.0, n), rng.normal(0, 5.0, n)
        if d.spec.real == "float":
            ref, dref = (v.astype(np.float32).astype(float) for v in (ref, dref))
        ctl.set_state(x, started, en)
        last = rng.integers(0, 1 << 32, n)
        for i in range(n):
            ctl.state.counts[i] = int(last[i])
            ctl.set_travel(i, int(rng.integers(-10 ** 9, 10 ** 9)))
            ctl.state.home[i] = float(rng.normal(0, 1.0))
        ctl.state.counting = 1
        calm = _calm(d, rng)
        jump = d.spec.supervision.count_jump if calm and d.spec.supervision.count_jump else None
        counts = last + (rng.integers(-2000, 2000, n) if jump is None else
                         np.array([rng.integers(-j, j + 1) for j in jump]))
        st = ctl.get_state()
        y, dy, moved = _count_inputs(d, st, counts)
        sup_in = _supervision_rows(d, ctl, rng, moved, calm)
        if calm:                         # the supervisor watches the measured position y, not the estimate
            ref = _calm_reference(d, rng, y, ref)
            if d.spec.real == "float":
                ref = ref.astype(np.float32).astype(float)
        status, tau_c = ctl.step_counts(counts, ref, dref)
        rows.append((x, started, en, y, dy, ref, dref) + sup_in)
        got.append(_outputs(d, tau_c, ctl.get_state(), counts=True))
        ok.append(_ok(d, status))
    return _equivalence_check("equivalence.counts_random", d, rows, got, ok,
                              f"{EQUIVALENCE_SAMPLES} random states, counter values and moves", counts=True)
