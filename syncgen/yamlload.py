"""Strict YAML reading: plain data, every value's line, no surprises.

PyYAML alone would silently keep the last of two duplicate keys, read `1e-4` as a string (YAML
1.1), expand an alias bomb into gigabytes, and build Python objects from tags. This reader
composes the node tree, refuses anchors/aliases, tags and duplicate keys, and returns plain
dicts, lists and scalars together with a map from YAML path (`axes[2].inertia`) to line number.
"""

from __future__ import annotations

import re

import yaml

from .errors import SpecError

MAX_BYTES = 1 << 20          # a spec is a page of text; anything bigger is a mistake
MAX_DEPTH = 32

_FLOAT = re.compile(r"""^[-+]?(?:
    (?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)?   # 1, 1.5, 1e-4, 1.e5
  | \.[0-9_]+(?:[eE][-+]?[0-9]+)?                        # .5, .5e3
  | \.(?:inf|Inf|INF) | \.(?:nan|NaN|NAN))$""", re.X)
_INT = re.compile(r"^[-+]?[0-9]+$")


class _Loader(yaml.SafeLoader):
    pass


def _scalar(node: yaml.ScalarNode):
    """A scalar's value: numbers by YAML 1.2 rules, true/false, null, else the string."""
    text = node.value
    if node.style is not None:          # quoted: always a string
        return text
    if text in ("", "~", "null", "Null", "NULL"):
        return None
    if text in ("true", "True", "TRUE"):
        return True
    if text in ("false", "False", "FALSE"):
        return False
    if _INT.match(text):
        return int(text)
    if _FLOAT.match(text):
        low = text.lower().lstrip("+")
        if low in (".inf",):
            return float("inf")
        if low == "-.inf":
            return float("-inf")
        if low == ".nan":
            return float("nan")
        return float(text.replace("_", ""))
    return text


def _path_join(base: str, key) -> str:
    if isinstance(key, int):
        return f"{base}[{key}]"
    return f"{base}.{key}" if base else str(key)


def load_yaml(data: bytes, source: str = "") -> tuple[object, dict[str, int]]:
    """Parse `data` into plain values and a {yaml_path: line} map. Raises SpecError."""
    if len(data) > MAX_BYTES:
        raise SpecError(f"file is {len(data)} bytes; a spec may be at most {MAX_BYTES}", source=source)
    if b"\0" in data:
        raise SpecError("file is binary (contains NUL bytes), not a YAML spec", source=source)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError(f"file is not UTF-8 text (byte {exc.start})", source=source) from None
    try:
        documents = list(yaml.compose_all(text, Loader=_Loader))
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else None
        raise SpecError(f"YAML syntax error: {exc.problem or exc.context}", line=line, source=source) from None
    except yaml.YAMLError as exc:
        raise SpecError(f"YAML error: {exc}", source=source) from None
    if not documents or documents[0] is None:
        raise SpecError("the file holds no YAML document", source=source)
    if len(documents) > 1:
        raise SpecError("the file holds several YAML documents; a spec is one", line=documents[1].start_mark.line + 1,
                        source=source)
    lines: dict[str, int] = {}
    seen: set[int] = set()

    def convert(node, path: str, depth: int):
        line = node.start_mark.line + 1
        lines.setdefault(path, line)
        if id(node) in seen:
            raise SpecError("YAML anchors and aliases are not allowed in a spec", path=path, line=line, source=source)
        seen.add(id(node))
        if depth > MAX_DEPTH:
            raise SpecError(f"nested deeper than {MAX_DEPTH} levels", path=path, line=line, source=source)
        if node.tag and node.tag.startswith("!") and not node.tag.startswith("!!"):
            raise SpecError(f"YAML tag {node.tag!r} is not allowed", path=path, line=line, source=source)
        if isinstance(node, yaml.ScalarNode):
            if node.tag not in _IMPLICIT_TAGS and node.tag != "tag:yaml.org,2002:str":
                raise SpecError(f"YAML tag {node.tag!r} is not allowed", path=path, line=line, source=source)
            return _scalar(node)
        if isinstance(node, yaml.SequenceNode):
            return [convert(item, _path_join(path, i), depth + 1) for i, item in enumerate(node.value)]
        if isinstance(node, yaml.MappingNode):
            out: dict = {}
            for key_node, value_node in node.value:
                if not isinstance(key_node, yaml.ScalarNode):
                    raise SpecError("a mapping key must be a plain name", path=path,
                                    line=key_node.start_mark.line + 1, source=source)
                key = key_node.value
                if key == "<<":
                    raise SpecError("YAML merge keys (<<) are not allowed in a spec", path=path,
                                    line=key_node.start_mark.line + 1, source=source)
                child = _path_join(path, key)
                if key in out:
                    raise SpecError(f"duplicate key {key!r} (first on line {lines.get(child)})", path=child,
                                    line=key_node.start_mark.line + 1, source=source)
                lines[child] = key_node.start_mark.line + 1
                out[key] = convert(value_node, child, depth + 1)
            return out
        raise SpecError("unsupported YAML node", path=path, line=line, source=source)  # pragma: no cover

    return convert(documents[0], "", 0), lines


_IMPLICIT_TAGS = {
    "tag:yaml.org,2002:str", "tag:yaml.org,2002:int", "tag:yaml.org,2002:float",
    "tag:yaml.org,2002:bool", "tag:yaml.org,2002:null", "tag:yaml.org,2002:timestamp",
    "tag:yaml.org,2002:value", "tag:yaml.org,2002:merge",
}
