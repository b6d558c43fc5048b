"""Matrix-vector products that exploit what the design knows about its constant matrices.

`apply(M, v)` returns the SX expression of M @ v. This first version is the dense product; the
structured forms (Sylvester-Hadamard by the fast Walsh-Hadamard transform, I + D H, diagonal,
sparse) replace it where they apply, with the same value.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def apply(M: np.ndarray, v: ca.SX) -> ca.SX:
    """M @ v for a constant matrix M and an SX column v."""
    return ca.DM(np.asarray(M, dtype=float)) @ v
