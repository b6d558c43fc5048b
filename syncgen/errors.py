"""User-facing errors. Anything else that escapes is a bug and may show a traceback.

Every message is made safe where it is formed, here, so that no caller can forget it: the file
name, the YAML path and the text are spec-controlled, so each is escaped (a character that is not
printable, such as ESC, BEL, CR, a newline or a bidirectional override, is shown as `\\x1b`,
`\\u202e`, ...: a spec cannot drive the user's terminal or forge a second line) and cut to an
excerpt (a 400 kB key or value cannot make a 400 kB message).
"""

from __future__ import annotations

MAX_SOURCE = 4096       # characters of the file name in a message (PATH_MAX: a real path is never cut)
MAX_PATH = 200          # of the YAML path
MAX_MESSAGE = 1000      # of the text (a SpecError's; an EnvironmentProblem quotes compiler output)


_NAMED = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def escape(text: str, limit: int | None = None) -> str:
    """`text` with every non-printable character escaped (`\\x1b`, `\\u2028`, `\\U0001f600` stays:
    it is printable; newline, CR and tab as `\\n`, `\\r`, `\\t`), cut to `limit` characters of escaped text with a note of what was cut."""
    text = str(text)
    if limit is not None and len(text) > 4 * limit:
        text = text[:4 * limit]             # bound the work; the cut is noted below
        cut_raw = True
    else:
        cut_raw = False
    out = []
    for ch in text:
        if ch.isprintable():
            out.append(ch)
        elif ch in _NAMED:
            out.append(_NAMED[ch])
        else:
            code = ord(ch)
            out.append(f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}")
    escaped = "".join(out)
    if limit is not None and (len(escaped) > limit or cut_raw):
        return escaped[:limit] + "... (cut)"
    return escaped


class SyncgenError(Exception):
    """Base class of every error that is the user's to fix. `exit_code` is the CLI status.

    `message`, `path` and `source` are stored escaped and cut (see the module docstring)."""

    exit_code = 2
    max_message: int | None = None

    def __init__(self, message: str, path: str = "", line: int | None = None, source: str = ""):
        self.message = escape(message, self.max_message)
        self.path = escape(path, MAX_PATH)
        self.line = line
        self.source = escape(source, MAX_SOURCE)
        super().__init__(str(self))

    def __str__(self) -> str:
        where = ""
        if self.source:
            where = self.source + (f":{self.line}" if self.line else "") + ": "
        elif self.line:
            where = f"line {self.line}: "
        return f"{where}{self.path + ': ' if self.path else ''}{self.message}"

    def as_dict(self) -> dict:
        return {"error": self.message, "path": self.path, "line": self.line,
                "file": self.source, "exit_code": self.exit_code}


class SpecError(SyncgenError):
    """The spec is invalid, or describes a design beyond numerical regularity (exit 2)."""

    max_message = MAX_MESSAGE


class EnvironmentProblem(SyncgenError):
    """A tool the command needs (a C compiler) is missing or broken (exit 3)."""

    exit_code = 3
