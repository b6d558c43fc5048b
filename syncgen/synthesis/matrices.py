"""The design's constant matrices: T, S, Omega and the loop's error map G, checked for regularity.

T is the spec's coupling matrix; for coupled_error S = diag(sign(diag T)) and Omega = I + diag(alpha) S T.
Each is rejected (SpecError, exit 2) when it is singular or its condition number exceeds COND_HARD for
the spec's real type; verify fails it above COND_WARN. `singular_scales` names where Omega would
be singular, so that the error can say which alpha to avoid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SpecError
from ..spec.model import Mode, Spec

COND_WARN = 1.0e3                                   # verify fails above this (exit 1)
COND_HARD = {"double": 1.0e10, "float": 1.0e5}      # the spec is rejected above this (exit 2)


@dataclass(frozen=True)
class Regularity:
    """Rank and conditioning of one matrix, from its singular values."""
    label: str           # "T", "Omega", "G"
    path: str            # the spec key it comes from
    rank: int
    n: int
    cond: float
    sigma_min: float
    sigma_max: float


def regularity(M: np.ndarray, label: str, path: str, real: str, source_spec: Spec | None = None) -> Regularity:
    """SVD-based rank and condition number; raises SpecError past numerical regularity."""
    sv = np.linalg.svd(M, compute_uv=False)
    n = M.shape[0]
    tol = sv[0] * n * np.finfo(float).eps if sv[0] > 0 else 0.0
    rank = int(np.sum(sv > tol))
    cond = float(sv[0] / sv[-1]) if sv[-1] > tol else math.inf
    reg = Regularity(label, path, rank, n, cond, float(sv[-1]), float(sv[0]))
    line = source_spec.line_of(path) if source_spec else None
    src = source_spec.source if source_spec else ""
    if rank < n:
        raise SpecError(f"{label} is singular (rank {rank} of {n}, smallest singular value {sv[-1]:.3g})",
                        path=path, line=line, source=src)
    if cond > COND_HARD[real]:
        raise SpecError(f"{label} is numerically singular: condition number {cond:.3g} exceeds the hard limit "
                        f"{COND_HARD[real]:.0e} for real: {real}", path=path, line=line, source=src)
    return reg


def singular_scales(alpha: np.ndarray, ST: np.ndarray) -> tuple[float, ...]:
    """Every s > 0 at which I + s diag(alpha) S T is singular: s = -1/mu for each negative real
    eigenvalue mu of diag(alpha) S T. For a scalar alpha (all equal), alpha * s are the singular alphas."""
    mus = np.linalg.eigvals(np.diag(alpha) @ ST)
    scale = max(1.0, float(np.max(np.abs(mus)))) if len(mus) else 1.0
    out = sorted({round(-1.0 / mu.real, 12) for mu in mus
                  if abs(mu.imag) <= 1e-9 * scale and mu.real < -1e-12 * scale})
    return tuple(out)


@dataclass(frozen=True)
class Matrices:
    """The spec's coupling matrices, the loop's error map G and their regularity checks."""
    T: np.ndarray | None
    S: np.ndarray | None
    Omega: np.ndarray | None
    G: np.ndarray
    G_inv: np.ndarray
    regularity: tuple[Regularity, ...]
    scales: tuple[float, ...]


def _singular_alpha_hint(alpha: np.ndarray, scales: tuple[float, ...]) -> str:
    """The error's suffix naming where Omega is singular nearest the given alpha ("" if nowhere)."""
    near = min(scales, key=lambda s: abs(s - 1.0)) if scales else None
    hint = ""
    if near is not None:
        hint = (f"; Omega is singular at alpha = {alpha[0] * near:.6g}" if np.all(alpha == alpha[0])
                else f"; Omega is singular at {near:.6g} x the given alpha")
    return hint


def _omega(spec: Spec, T: np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple[float, ...], Regularity]:
    """S = diag(sign(diag T)), Omega = I + diag(alpha) S T, its singular scales and its regularity."""
    d = np.diag(T)
    if np.any(d == 0):
        k = int(np.flatnonzero(d == 0)[0])
        raise SpecError(f"T[{k}][{k}] is 0: coupled_error needs S = diag(sign(diag T)) and so a diagonal "
                        "without zeros", path="coupling.matrix", line=spec.line_of("coupling.matrix"),
                        source=spec.source)
    S = np.diag(np.sign(d))
    alpha = np.array(spec.coupling.alpha)
    scales = singular_scales(alpha, S @ T)
    Omega = np.eye(spec.n) + np.diag(alpha) @ S @ T
    try:
        reg = regularity(Omega, "Omega = I + alpha S T", "coupling.alpha", spec.real, spec)
    except SpecError as exc:
        hint = _singular_alpha_hint(alpha, scales)
        raise SpecError(exc.message + hint, path=exc.path, line=exc.line, source=exc.source) from None
    return S, Omega, scales, reg


def coupling_matrices(spec: Spec, mode: Mode) -> Matrices:
    """T, S, Omega (as the mode has them), checked for regularity, and G with its inverse."""
    n = spec.n
    regs: list[Regularity] = []
    T = S = Omega = None
    scales: tuple[float, ...] = ()
    if spec.coupling.matrix is not None:
        T = np.array(spec.coupling.matrix, dtype=float)
        regs.append(regularity(T, "T", "coupling.matrix", spec.real, spec))
    if mode is Mode.COUPLED_ERROR:
        S, Omega, scales, reg = _omega(spec, T)
        regs.append(reg)
    G = {Mode.TRACKING: np.eye(n), Mode.SYNC: T, Mode.COUPLED_ERROR: Omega,
         Mode.COUPLED_CONTROL: np.eye(n)}[mode]
    return Matrices(T, S, Omega, G, np.linalg.inv(G), tuple(regs), scales)
