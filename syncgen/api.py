"""The library API behind the CLI: each function is one command."""

from __future__ import annotations

from pathlib import Path

from . import codegen
from . import simulate as _sim
from .design import design
from .spec import Spec


def build(spec: Spec, out_dir: str | Path = "generated") -> Path:
    """Design `spec` and write its C (atomically) to out_dir/<name>/. Returns that folder."""
    d = design(spec)
    return codegen.write(codegen.render(d), Path(out_dir), spec.name)


def check_build(spec: Spec, out_dir: str | Path = "generated") -> list[str]:
    """The files of out_dir/<name>/ that a build would change (empty: up to date)."""
    d = design(spec)
    return codegen.stale_files(codegen.render(d), Path(out_dir) / spec.name)


def simulate(spec: Spec, cc: str | None = None) -> _sim.SimResult:
    """Run the compiled validation simulation of `spec`."""
    return _sim.simulate(design(spec), cc=cc)


def verify(spec: Spec, sweep: int = 0, cc: str | None = None):
    from . import verify as _verify
    return _verify.verify(spec, sweep=sweep, cc=cc)
