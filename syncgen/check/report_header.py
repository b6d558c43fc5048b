"""The C API of a generated `<name>.h`, read back from the header itself for `syncgen report`.

The header is the API's documentation: every macro, type and function is declared there with its
comment (above it, or at the end of its line). Reading the generated text (rather than repeating
the template's data) keeps the report right whatever the header grows (sensors, supervision):
each declaration is listed with the comment that documents it.

Only the subset of C that `controller.h.j2` writes is understood: `#define NAME value`, `typedef
... name;`, `struct name { fields };` and function prototypes (possibly over several lines).
Include guards, `extern "C"` and tool-suppression comments (`cppcheck-suppress ...`) are left out.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

_DEFINE = re.compile(r"#define\s+(\w+)(?:\s+(.*?))?\s*$")
_TRAILING = re.compile(r"^(.*?)\s*/\*(.*?)\*/\s*$")
_FUNCTION = re.compile(r"^([\w\s\*]+?)\b(\w+)\s*\((.*)\)\s*;$", re.S)
_TYPEDEF = re.compile(r"^typedef\s+(.*?)\b(\w+)\s*;$", re.S)
_SUPPRESS = re.compile(r"^\s*(cppcheck-suppress|MISRA C:2012 Rule)")


@dataclass(frozen=True)
class Symbol:
    name: str
    kind: str            # macro | type | struct | function | field
    declaration: str     # the C text, whitespace collapsed
    doc: str             # its comment, as prose


def _prose(comment: str) -> str:
    """A C comment's text without the comment markers and leading ` * `, lines joined."""
    body = comment.strip()
    body = body[2:] if body.startswith("/*") else body
    body = body[:-2] if body.endswith("*/") else body
    lines = [re.sub(r"^\s*\*\s?", "", line).rstrip() for line in body.splitlines()]
    out = ""
    for line in (line for line in lines if line.strip()):     # wrapped prose joined; indented lines kept
        out += ("" if not out else "\n" if line.startswith(" ") or out.endswith(":") else " ") + \
            (line if line.startswith(" ") else line.strip())
    return out.strip()


def _comments_and_code(text: str):
    """Split the header into ("comment", text) and ("code", line) items, in order."""
    items, i, lines = [], 0, text.splitlines()
    while i < len(lines):
        line = lines[i].strip()
        if line.startswith("/*"):
            block = [lines[i]]
            while "*/" not in block[-1] and i + 1 < len(lines):
                i += 1
                block.append(lines[i])
            items.append(("comment", "\n".join(block)))
        elif line:
            items.append(("code", line))
        else:
            items.append(("blank", ""))
        i += 1
    return items


def _split_trailing(line: str) -> tuple[str, str]:
    m = _TRAILING.match(line)
    return (m.group(1).strip(), _prose("/*" + m.group(2) + "*/")) if m and not line.startswith("/*") else (line, "")


def _statement(items, k: int) -> tuple[str, str, int]:
    """The C statement starting at items[k] (joined over lines until `;`, `{` or `}`), its trailing
    comment, and the index after it."""
    code, trailing = _split_trailing(items[k][1])
    parts = [code]
    while not parts[-1].endswith((";", "{", "}", "};")) and not parts[-1].startswith("#") \
            and k + 1 < len(items) and items[k + 1][0] == "code":
        k += 1
        more, more_doc = _split_trailing(items[k][1])
        parts.append(more)
        trailing = trailing or more_doc
    return " ".join(" ".join(parts).split()), trailing, k + 1


def _symbol(code: str, doc: str) -> Symbol | None:
    m = _DEFINE.match(code)
    if m:
        if m.group(1).endswith("_H") and not m.group(2):          # the include guard
            return None
        return Symbol(m.group(1), "macro", code, doc)
    if code.startswith("#") or code.startswith("extern") or code in ("}", "};"):
        return None
    m = _TYPEDEF.match(code)
    if m:
        return Symbol(m.group(2), "type", code, doc)
    m = _FUNCTION.match(code)
    if m:
        return Symbol(m.group(2), "function", code, doc)
    m = re.match(r"^struct\s+(\w+)\s*\{$", code)
    if m:
        return Symbol(f"struct {m.group(1)}", "struct", code.rstrip("{").strip(), doc)
    m = re.match(r"^(.*?)\b(\w+)\s*(\[[^\]]*\])?\s*;$", code)
    if m:
        return Symbol(m.group(2), "field", code, doc)
    return None


def _fallback(sym: Symbol) -> Symbol:
    """The meaning of the few symbols the header declares without a comment (their names say it)."""
    if sym.doc:
        return sym
    doc = ""
    if sym.kind == "macro" and sym.name.endswith("_N_AXES"):
        doc = "number of axes: the length of q, dq, ref, dref and tau"
    elif sym.kind == "macro" and sym.name.endswith("_N_STATES"):
        doc = "number of observer states: the length of the state's x"
    elif sym.kind == "type" and sym.name.endswith("_real"):
        doc = "the real type of every input, output and state (the spec's `real`)"
    elif sym.kind == "type" and sym.declaration.startswith("typedef struct"):
        doc = f"the controller state, {sym.declaration.split()[1]} {sym.declaration.split()[2]} (above)"
    return Symbol(sym.name, sym.kind, sym.declaration, doc)


def parse_header(text: str) -> list[Symbol]:
    """Every declaration of a generated header with its documentation, in the header's order.
    A comment directly above a declaration (no blank line between) documents it; a comment at the
    end of the line adds to that. The file's leading comment is not a symbol's."""
    items = _comments_and_code(text)
    out, pending, k, struct = [], "", 0, None
    while k < len(items):
        kind, value = items[k]
        if kind == "comment":
            prose = _prose(value)
            if prose.startswith("cppcheck-suppress") and " ; " in prose:    # its reason documents the next line
                pending = "\n".join(p for p in (pending, prose.split(" ; ", 1)[1]) if p)
            elif not _SUPPRESS.match(prose):
                pending = prose
            k += 1
            continue
        if kind == "blank":
            pending, k = "", k + 1
            continue
        code, trailing, k = _statement(items, k)
        sym = _symbol(code, "\n".join(p for p in (pending, trailing) if p))
        if code in ("}", "};"):
            struct = None
        elif sym is not None and sym.kind == "field" and struct:
            out.append(Symbol(f"{struct}.{sym.name}", "field", sym.declaration, sym.doc))
        elif sym is not None:
            out.append(sym)
            struct = sym.name if sym.kind == "struct" else struct
        pending = ""
    return [_fallback(sym) for sym in out]
