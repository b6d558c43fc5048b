"""C text filters: literals (and, with them, the names) that generated files are written with.

Pure functions of Python values: the design stage writes its kernel with them and the templates
their constants, so every real literal in a generated file comes from one place.
"""

from __future__ import annotations

import numpy as np


def real_literal(value: float, real: str) -> str:
    """A C literal of `value` in type `real` ('double' or 'float'), exact round trip.

    >>> real_literal(2500.0, "float"), real_literal(1e-5, "double"), real_literal(-0.5, "float")
    ('2500.0f', '1e-05', '(-0.5f)')
    """
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"non-finite constant {value} in the control law")
    text = str(np.float32(value)) if real == "float" else repr(value)
    if "e" not in text and "." not in text:
        text += ".0"
    if real == "float":
        text += "f"
    return f"({text})" if text.startswith("-") else text
