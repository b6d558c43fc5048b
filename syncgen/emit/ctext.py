"""C text filters: literals (and, with them, the names) that generated files are written with.

Pure functions of Python values: the design stage writes its kernel with them and the templates
their constants, so every real literal in a generated file comes from one place.
"""

from __future__ import annotations

import numpy as np


class ConstantRangeError(ValueError):
    """A constant that the real type cannot hold (not finite, or beyond float's range)."""


def real_literal(value: float, real: str) -> str:
    """A C literal of `value` in type `real` ('double' or 'float'), exact round trip.

    >>> real_literal(2500.0, "float"), real_literal(1e-5, "double"), real_literal(-0.5, "float")
    ('2500.0f', '1e-05', '(-0.5f)')
    """
    value = float(value)
    if not np.isfinite(value):
        raise ConstantRangeError(f"non-finite constant {value} in the control law")
    if real == "float" and abs(value) > float(np.finfo(np.float32).max):
        raise ConstantRangeError(f"constant {value:.6g} is beyond the range of float (3.4e38)")
    text = str(np.float32(value)) if real == "float" else repr(value)
    if "e" not in text and "." not in text:
        text += ".0"
    if real == "float":
        text += "f"
    return f"({text})" if text.startswith("-") else text


# Characters that may appear as themselves in generated comment text: the C basic source character
# set without backslash (a line splice) and without `?` pairs (trigraphs such as ??/, a backslash).
_COMMENT_PLAIN = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"
                           " +-*/()[]{},.;:=<>^_!%&|~'\"#?")


def comment_text(text: str) -> str:
    """`text` (free text from a spec: a unit, an expression) made inert inside a C block comment.

    One line, ASCII: any other character (newline, backslash, control, non-ASCII) is written as
    <U+XXXX>; the sequences that could end or nest a comment or form a trigraph (`*/`, `/*`, `//`,
    `??`) get a space inside. So nothing can end the comment early, splice a line or reach the
    preprocessor, and MISRA C:2012 Rule 3.1 holds.

    >>> comment_text("a */ b??/")
    'a * / b? ?/'
    """
    out = "".join(ch if ch in _COMMENT_PLAIN else f"<U+{ord(ch):04X}>" for ch in str(text))
    while True:
        safe = out.replace("*/", "* /").replace("/*", "/ *").replace("//", "/ /").replace("??", "? ?")
        if safe == out:
            return out
        out = safe
