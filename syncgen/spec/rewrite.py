"""Set values in a spec's text and keep every other byte: `syncgen tune` writes a spec identical to
the input except the gains.

A ruamel.yaml round trip (load, then dump) would re-flow the multi-line flow mappings the specs use
(`plant: {...,` continued on the next lines) onto one line, whatever the width. So ruamel is used here
only to locate: its composed node graph gives the exact character span of every key and value, and
only the span of each value set is replaced (or a new entry inserted). Comments (an end-of-line comment
after a changed value keeps its column where there is room), blank lines, key order, quoting, flow and
block style, the `description: >` block and the line endings are kept as they are.

Numbers are written with 6 significant digits, and always in a form YAML 1.1 (PyYAML) reads as a number:
`1.25e-5` is written `1.25e-5`, `1e-05` as `1.0e-5`, `1e+06` as `1.0e+6`. A list whose entries are
equal (at those 6 digits) is written as one number, which the format reads as the value of every axis.
"""

from __future__ import annotations

import math
import numbers
import re

from ruamel.yaml import YAML
from ruamel.yaml.nodes import CollectionNode, MappingNode, ScalarNode

_NULLS = ("", "~", "null", "Null", "NULL")
_COMMENT_GAP = re.compile(r"[\]}]*( +)#")       # closing brackets, then the gap before a comment


def with_values(text: str, values: dict[str, float | list[float]], header: str | None = None) -> str:
    """`text` with each dotted key path of `values` (`"control.law.K"`) set to its value.

    A missing key is added at the end of its mapping (missing mappings too), in that mapping's style.
    `header` (split on newlines) becomes `# ...` lines at the very top. Raises ValueError for a path
    through something that is not a mapping, a path to a mapping, or a value that is not finite numbers.
    """
    newline = "\r\n" if "\r\n" in text else "\n"
    for path, value in values.items():
        text = _set(text, path, _literal(path, value), newline)
    if header is not None:
        bom = "\ufeff" if text.startswith("\ufeff") else ""
        lines = "".join(f"# {line}".rstrip() + newline for line in header.splitlines() or [""])
        text = bom + lines + text[len(bom):]
    return text


def _literal(path: str, value) -> str:
    items = [value] if isinstance(value, numbers.Real) else value
    try:
        texts = [_number(path, x) for x in items]
    except TypeError:
        raise ValueError(f"{path}: not a number or a list of numbers: {value!r}") from None
    if not texts:
        raise ValueError(f"{path}: an empty list")
    return texts[0] if len(set(texts)) == 1 else "[" + ", ".join(texts) + "]"


def _number(path: str, x) -> str:
    if isinstance(x, bool) or not isinstance(x, numbers.Real) or not math.isfinite(x):
        raise ValueError(f"{path}: not a finite number: {x!r}")
    text = f"{float(x):.6g}"
    if "e" in text:                     # YAML 1.1 floats need a dot and a signed exponent
        mantissa, exponent = text.split("e")
        text = f"{mantissa if '.' in mantissa else mantissa + '.0'}e{int(exponent):+d}"
    return text


def _set(text: str, path: str, literal: str, newline: str) -> str:
    keys = path.split(".")
    if not all(keys):
        raise ValueError(f"{path!r}: not a dotted key path")
    parent = YAML(typ="rt").compose(text)
    for i, key in enumerate(keys):
        if not isinstance(parent, MappingNode):
            where = ".".join(keys[:i]) or "the document"
            raise ValueError(f"{path}: {where} is not a mapping")
        hit = next(((k, v) for k, v in parent.value if isinstance(k, ScalarNode) and k.value == key), None)
        if hit is None:
            return _insert(text, parent, keys[i:], literal, newline)
        k, v = hit
        null = isinstance(v, ScalarNode) and not v.style and v.value in _NULLS
        if i == len(keys) - 1 or null:
            if isinstance(v, MappingNode) and i == len(keys) - 1:
                raise ValueError(f"{path}: is a mapping, not a value")
            return _replace(text, parent, k, v, keys[i:], literal, newline)
        parent = v
    raise AssertionError("unreachable")


def _replace(text, parent, key, value, keys, literal, newline) -> str:
    start, end = value.start_mark.index, _end(text, key, value)
    inline = isinstance(value, ScalarNode) or value.flow_style
    if len(keys) == 1 and inline and start < value.end_mark.index:
        return _splice(text, start, end, literal)
    # no value (`key:`), a null mapping on the path, or a block sequence: write the whole entry
    entry = _entry(keys, literal, key.start_mark.column, parent.flow_style, newline)
    return text[:key.start_mark.index] + entry + text[end:]


def _insert(text, parent, keys, literal, newline) -> str:
    if parent.flow_style:
        if not parent.value:
            at = parent.start_mark.index + 1
            return text[:at] + _entry(keys, literal, 0, True, newline) + text[at:]
        at = _end(text, *parent.value[-1])
        return text[:at] + ", " + _entry(keys, literal, 0, True, newline) + text[at:]
    column = parent.value[0][0].start_mark.column     # a block mapping has at least one key
    at = _end(text, *parent.value[-1])
    eol = text.find("\n", at)                          # after the last line's end-of-line comment
    eol = len(text) if eol < 0 else eol - (text[eol - 1] == "\r")
    entry = _entry(keys, literal, column, False, newline)
    return text[:eol] + newline + " " * column + entry + text[eol:]


def _entry(keys, literal, indent, flow, newline) -> str:
    """`k1: literal`, or `k1: {k2: literal}` / `k1:` and an indented `k2: literal` for a longer path."""
    if len(keys) == 1:
        return f"{keys[0]}: {literal}"
    inner = _entry(keys[1:], literal, indent + 2, flow, newline)
    return f"{keys[0]}: {{{inner}}}" if flow else f"{keys[0]}:{newline}{' ' * (indent + 2)}{inner}"


def _end(text, key, node) -> int:
    """Where the text of the entry `key: node` ends: after the last character of its last value."""
    while isinstance(node, CollectionNode) and not node.flow_style and node.value:
        key, node = node.value[-1] if isinstance(node, MappingNode) else (None, node.value[-1])
    start, end = node.start_mark.index, node.end_mark.index
    if start == end:                    # no value: ruamel puts it at the next token
        return text.index(":", key.end_mark.index) + 1 if key is not None else len(text[:start].rstrip())
    return start + len(text[start:end].rstrip())   # a block scalar's span ends with its line breaks


def _splice(text: str, start: int, end: int, new: str) -> str:
    """Replace text[start:end] by `new`, keeping an end-of-line comment after it in its column."""
    gap = _COMMENT_GAP.match(text, end)
    if gap is None or "\n" in text[start:end]:
        return text[:start] + new + text[end:]
    spaces = max(1, len(gap.group(1)) - (len(new) - (end - start)))
    return text[:start] + new + text[end:gap.start(1)] + " " * spaces + text[gap.end(1):]
