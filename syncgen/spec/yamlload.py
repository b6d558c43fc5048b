"""Strict YAML reading: plain data, every value's line, no surprises.

PyYAML alone would silently keep the last of two duplicate keys, read `1e-4` as a string (YAML
1.1), expand an alias bomb into gigabytes, build Python objects from tags, and recurse once per
nesting level. This reader builds the tree itself from the parser's events, refuses anchors,
aliases, tags, merge keys, duplicate keys and deep nesting, and returns plain dicts, lists and
scalars together with a map from YAML path (`axes[2].inertia`) to line number.
"""

from __future__ import annotations

import bisect
import re

import yaml

from ..errors import SpecError

MAX_BYTES = 1 << 20          # a spec is a page of text; anything bigger is a mistake
MAX_DEPTH = 32

_FLOAT = re.compile(r"""^[-+]?(?:
    (?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)?   # 1, 1.5, 1e-4, 1.e5
  | \.[0-9_]+(?:[eE][-+]?[0-9]+)?                        # .5, .5e3
  | \.(?:inf|Inf|INF) | \.(?:nan|NaN|NAN))$""", re.X)
_INT = re.compile(r"^[-+]?[0-9]+$")


# libyaml's C parser when PyYAML has it (a 1 MiB file parses in well under a second; the pure-Python
# parser takes several). Only the parser is used: the tree is built here, from its events.
_Parser = getattr(yaml, "CSafeLoader", None) or yaml.SafeLoader


def _scalar(event: yaml.ScalarEvent):
    """A scalar's value: numbers by YAML 1.2 rules, true/false, null, else the string."""
    text = event.value
    if event.style:                     # quoted or block (| >): always a string
        return text
    if text in ("", "~", "null", "Null", "NULL"):
        return None
    if text in ("true", "True", "TRUE"):
        return True
    if text in ("false", "False", "FALSE"):
        return False
    if _INT.match(text):
        # beyond 30 digits an integer is not a spec value; as a float it is inf or out of range
        # (and int() refuses more than 4300 digits)
        return int(text) if len(text) <= 30 else float(text)
    if _FLOAT.match(text):
        low = text.lower().lstrip("+")
        if low == ".inf":
            return float("inf")
        if low == "-.inf":
            return float("-inf")
        if low.lstrip("-") == ".nan":
            return float("nan")
        try:
            return float(text.replace("_", ""))
        except ValueError:              # digits only of underscores, such as `._`
            return text
    return text


def _path_join(base: str, key) -> str:
    """`base.key`, or `base[key]` for a sequence index."""
    if isinstance(key, int):
        return f"{base}[{key}]"
    return f"{base}.{key}" if base else str(key)


class _Frame:
    """A mapping or sequence being built: its value, YAML path and, for a mapping, the pending key."""

    __slots__ = ("value", "path", "key")

    def __init__(self, value, path: str):
        self.value, self.path, self.key = value, path, None


def _decode(data: bytes, source: str) -> str:
    """The file's text; raises SpecError for a file too large, binary or not UTF-8."""
    if len(data) > MAX_BYTES:
        raise SpecError(f"file is {len(data)} bytes; a spec may be at most {MAX_BYTES}", source=source)
    if b"\0" in data:
        raise SpecError("file is binary (contains NUL bytes), not a YAML spec", source=source)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError(f"file is not UTF-8 text (byte {exc.start})", source=source) from None


class _Tree:
    """The plain-value tree built from the parser's events, with the line of every YAML path."""

    def __init__(self, text: str, source: str):
        """An empty tree for the file `source` whose text is `text`."""
        self.source = source
        self.lines: dict[str, int] = {}
        self.stack: list[_Frame] = []
        self.root = None
        self.documents = 0
        # Line numbers as editors and grep -n count them: only "\n" ends a line (PyYAML's marks also
        # count U+2028, U+2029 and U+0085, as YAML 1.1 does).
        self.breaks = [i for i, ch in enumerate(text) if ch == "\n"]

    def line_of(self, mark) -> int:
        """The 1-based line of a parser mark, counting "\n" only."""
        return bisect.bisect_left(self.breaks, mark.index) + 1

    def fail(self, message: str, path: str, line: int):
        """Raise the SpecError for this file at `path`, `line`."""
        raise SpecError(message, path=path, line=line, source=self.source)

    def next_path(self) -> str:
        """The path of the next value (for a key: its mapping's path)."""
        if not self.stack:
            return ""
        top = self.stack[-1]
        if isinstance(top.value, list):
            return _path_join(top.path, len(top.value))
        return top.path if top.key is None else _path_join(top.path, top.key)

    def place(self, value, line: int) -> str:
        """Put a new value into the innermost container (or make it the root); return its path."""
        if not self.stack:
            self.root = value
            self.lines.setdefault("", line)
            return ""
        top = self.stack[-1]
        if isinstance(top.value, list):
            path = _path_join(top.path, len(top.value))
            top.value.append(value)
            self.lines.setdefault(path, line)
            return path
        if top.key is None:             # the value is a key (a scalar's text)
            if value == "<<":
                self.fail("YAML merge keys (<<) are not allowed in a spec", top.path, line)
            child = _path_join(top.path, value)
            if value in top.value:
                self.fail(f"duplicate key {value!r} (first on line {self.lines.get(child)})", child, line)
            top.key = value
            self.lines[child] = line
            return child
        child = _path_join(top.path, top.key)
        top.value[top.key] = value
        top.key = None
        return child

    def feed(self, event: yaml.Event) -> None:
        """Apply one parser event: count documents, open and close containers, place scalars."""
        line = self.line_of(event.start_mark)
        if isinstance(event, yaml.DocumentStartEvent):
            self.documents += 1
            if self.documents > 1:
                self.fail("the file holds several YAML documents; a spec is one", "", line)
            return
        if not isinstance(event, (yaml.ScalarEvent, yaml.SequenceStartEvent, yaml.MappingStartEvent,
                                  yaml.AliasEvent, yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            return
        here = self.next_path()
        if isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            self.stack.pop()
            return
        if isinstance(event, yaml.AliasEvent) or event.anchor is not None:
            self.fail("YAML anchors and aliases are not allowed in a spec", here, line)
        if event.tag is not None:
            self.fail(f"YAML tag {event.tag!r} is not allowed", here, line)
        stack = self.stack
        key_position = bool(stack) and isinstance(stack[-1].value, dict) and stack[-1].key is None
        if isinstance(event, yaml.ScalarEvent):
            self.place(event.value if key_position else _scalar(event), line)   # a key is its text
            return
        if key_position:
            self.fail("a mapping key must be a plain name", here, line)
        if len(stack) >= MAX_DEPTH:
            self.fail(f"nested deeper than {MAX_DEPTH} levels", here, line)
        value = [] if isinstance(event, yaml.SequenceStartEvent) else {}
        stack.append(_Frame(value, self.place(value, line)))


def _syntax_error(exc: yaml.MarkedYAMLError, tree: _Tree) -> SpecError:
    """The SpecError for a YAML syntax error, at the line to fix."""
    mark = exc.problem_mark or exc.context_mark
    line = tree.line_of(mark) if mark else None
    message = f"YAML syntax error: {exc.problem or exc.context}"
    if exc.context and "flow" in exc.context and exc.context_mark and tree.line_of(exc.context_mark) != line:
        # an unclosed [ or {: the line to fix is where it opened, not where the parser gave up
        message += f" ({exc.context} that opened on line {tree.line_of(exc.context_mark)})"
        line = tree.line_of(exc.context_mark)
    return SpecError(message, line=line, source=tree.source)


def load_yaml(data: bytes, source: str = "") -> tuple[object, dict[str, int]]:
    """Parse `data` into plain values and a {yaml_path: line} map. Raises SpecError.

    The tree is built from the parser's events, without recursion: anchors, aliases, tags, merge
    keys, duplicate keys and nesting deeper than MAX_DEPTH are refused where they occur.
    """
    text = _decode(data, source)
    tree = _Tree(text, source)
    try:
        for event in yaml.parse(text, Loader=_Parser):
            tree.feed(event)
    except yaml.MarkedYAMLError as exc:
        raise _syntax_error(exc, tree) from None
    except yaml.YAMLError as exc:
        raise SpecError(f"YAML error: {exc}", source=source) from None
    if not tree.documents:
        raise SpecError("the file holds no YAML document", source=source)
    return tree.root, tree.lines
