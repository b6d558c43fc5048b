"""User-facing errors. Anything else that escapes is a bug and may show a traceback."""

from __future__ import annotations


class SyncgenError(Exception):
    """Base class of every error that is the user's to fix. `exit_code` is the CLI status."""

    exit_code = 2

    def __init__(self, message: str, path: str = "", line: int | None = None, source: str = ""):
        self.message = message
        self.path = path
        self.line = line
        self.source = source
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


class EnvironmentProblem(SyncgenError):
    """A tool the command needs (a C compiler) is missing or broken (exit 3)."""

    exit_code = 3
