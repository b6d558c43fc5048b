"""The library API behind the CLI: each function is one command."""

from __future__ import annotations

from pathlib import Path

from . import emit
from .check.simulate import SimResult, simulate as _simulate
from .check.verify import Report, verify as _verify
from .synthesis import design
from .emit.fmu import fmu_name, package_fmu
from .spec.model import Spec


def _files(spec: Spec, fmu: bool, cc: str | None) -> dict[str, bytes]:
    d = design(spec)
    files = emit.render(d)
    if fmu:
        files = emit.with_files(files, {fmu_name(spec.name): package_fmu(d, files, cc=cc)})
    return files


def build(spec: Spec, out_dir: str | Path = "generated", on_wait=None, fmu: bool = False,
          cc: str | None = None) -> Path:
    """Design `spec` and write its C (atomically) to out_dir/<name>/. Returns that folder.
    `on_wait()` is called if another build into out_dir has to finish first. With `fmu`, the same
    write also holds <name>.fmu, the controller as an FMI 2.0 co-simulation FMU (compiled with `cc`)."""
    return emit.write(_files(spec, fmu, cc), Path(out_dir), spec.name, on_wait=on_wait)


def check_build(spec: Spec, out_dir: str | Path = "generated", fmu: bool = False) -> list[str]:
    """The files of out_dir/<name>/ that a build (with `fmu`: build --fmu) would change (empty: up to date)."""
    return emit.stale_files(_files(spec, fmu, None), Path(out_dir) / spec.name)


def simulate(spec: Spec, cc: str | None = None) -> SimResult:
    """Run the compiled validation simulation of `spec`."""
    return _simulate(design(spec), cc=cc)


def verify(spec: Spec, sweep: int = 0, cc: str | None = None, seed: int | None = None, progress=None,
           scheduler: str | None = None, plot_dir: str | Path | None = None) -> Report:
    """Every check of `spec` with its figure, threshold and verdict; `sweep` Monte Carlo runs over
    the spec's plant uncertainty and `sweep.gains` (`progress(k)` is called as runs finish), on the
    Dask cluster at `scheduler` (an address tcp://host:8786 or a scheduler file) if given, else locally;
    `plot_dir`: write the pass/fail map over the spec's `sweep.map` there (<name>_gain_map.png)."""
    return _verify(spec, sweep=sweep, cc=cc, seed=seed, progress=progress, scheduler=scheduler,
                   plot_dir=None if plot_dir is None else Path(plot_dir))


def report(spec: Spec, out: str | Path, sweep: int = 0, cc: str | None = None, seed: int | None = None,
           progress=None) -> tuple[Path, Report]:
    """`syncgen report`: write one self-contained HTML page of `spec` to `out` (atomically): the spec,
    every check of one verify run (the Report returned, the one the page shows), the simulation's plots,
    the sweep's results with `sweep` runs, and the generated C API."""
    from .check.report import write_report
    return write_report(spec, out, sweep=sweep, seed=seed, cc=cc, progress=progress)


def tune(spec: Spec, text: str, bandwidth: float | None = None, settling_time: float | None = None,
         sync_bandwidth: float | None = None, cc: str | None = None):
    """`syncgen tune`: the gains for a closed-loop `bandwidth` (Hz) or 2% `settling_time` (s), the difference
    coordinates at `sync_bandwidth` (Hz); `text` is the spec's text, which the tuned spec keeps but for the
    gains. Returns check.tune.Tuned (its `text` verified); raises tune.Infeasible (exit 1), tune.TuneError."""
    from .check import tune as _tune
    p = _tune.pole(bandwidth, settling_time)
    p_sync = None if sync_bandwidth is None else _tune.pole(sync_bandwidth)
    return _tune.tune(spec, text, p, p_sync, settling=settling_time is not None,
                      verify=lambda s: _verify(s, cc=cc))

