"""The `syncgen` command: flags in, one library call, exit status out.

Exit status: 0 all good; 1 a check failed (verify, build --check); 2 the spec cannot be built;
3 an environment problem (no C compiler where one is needed).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from . import api
from .errors import EnvironmentProblem, SyncgenError
from .spec.loader import load
from .toolchain.cc import CompileError
from .toolchain.target import summary as target_summary
from .version import __version__


def _fail(exc: SyncgenError, as_json: bool) -> None:
    if as_json:
        click.echo(json.dumps(exc.as_dict()))
    else:
        click.echo(f"syncgen: error: {exc}", err=True)
    sys.exit(exc.exit_code)


def _run(as_json: bool, fn):
    """Call fn(); turn user errors into their message and exit status, never a traceback."""
    try:
        return fn()
    except SyncgenError as exc:
        _fail(exc, as_json)
    except CompileError as exc:   # the generated code did not compile: a broken toolchain or a syncgen bug
        _fail(EnvironmentProblem(f"the generated C did not compile: {exc.output[:4000]}"), as_json)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="syncgen")
def main() -> None:
    """Synchronized multi-axis motion controllers: YAML spec -> verified C99."""


@main.command()
@click.argument("spec", type=click.Path(dir_okay=False, path_type=Path))
@click.option("-o", "--out", "out_dir", default="generated", show_default=True,
              type=click.Path(file_okay=False, path_type=Path), help="Folder to write <name>/ into.")
@click.option("--check", is_flag=True, help="Write nothing; exit 1 listing the files a build would change.")
def build(spec: Path, out_dir: Path, check: bool) -> None:
    """Generate the C controller, simulation, CMakeLists.txt and manifest for SPEC."""
    s = _run(False, lambda: load(spec))
    if check:
        stale = _run(False, lambda: api.check_build(s, out_dir))
        for name in stale:
            click.echo(f"stale: {out_dir / s.name / name}")
        if stale:
            sys.exit(1)
        click.echo(f"up to date: {out_dir / s.name}")
        return
    def waiting() -> None:
        click.echo(f"syncgen: waiting for another build into {out_dir} to finish", err=True)
    target = _run(False, lambda: api.build(s, out_dir, on_wait=waiting))
    manifest = json.loads((target / "manifest.json").read_text())
    click.echo(f"wrote {target}/ ({', '.join(sorted(manifest['files']) + ['manifest.json'])})")
    click.echo(f"step: {manifest['step_operations']} arithmetic operations, "
               f"{manifest['step_other_operations']} other operations")
    footprint = target_summary(target)      # None (silent) without the cross compiler
    if footprint:
        click.echo(footprint)


@main.command()
@click.argument("spec", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="The report as JSON.")
@click.option("--sweep", default=0, type=click.IntRange(min=0), metavar="N",
              help="Also run N Monte Carlo simulations over the spec's simulation.uncertainty ranges.")
@click.option("--seed", type=click.IntRange(min=0), help="Seed of the sweep (default: the spec's).")
def verify(spec: Path, as_json: bool, sweep: int, seed: int | None) -> None:
    """Check SPEC's design: conditioning, stability certificate, compiled C, C vs CasADi,
    simulation against acceptance, fault tolerance, robustness."""
    s = _run(as_json, lambda: load(spec))
    if sweep and not as_json:
        with click.progressbar(length=sweep, label="sweep", file=sys.stderr) as bar:
            report = _run(as_json, lambda: api.verify(s, sweep=sweep, seed=seed, progress=bar.update))
    else:
        report = _run(as_json, lambda: api.verify(s, sweep=sweep, seed=seed))
    click.echo(json.dumps(report.as_dict(), indent=2) if as_json else report.text())
    sys.exit(0 if report.passed else 1)


@main.command()
@click.argument("spec", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="The metrics as JSON.")
@click.option("--plot", "plot_dir", type=click.Path(file_okay=False, path_type=Path),
              help="Write PNG plots (errors, torques, sync error) into this folder.")
@click.option("--csv", "csv_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Write the simulated trace as CSV.")
def simulate(spec: Path, as_json: bool, plot_dir: Path | None, csv_path: Path | None) -> None:
    """Run SPEC's compiled validation simulation and print its metrics."""
    s = _run(as_json, lambda: load(spec))
    result = _run(as_json, lambda: api.simulate(s))
    written = []
    if csv_path:
        csv_path.write_text(result.csv)
        written.append(str(csv_path))
    if plot_dir:
        from .check.plots import plot_all
        written += [str(p) for p in plot_all(s, result, plot_dir)]
    data = result.metrics.as_dict()
    if as_json:
        click.echo(json.dumps(data, indent=2))
        return
    click.echo(f"{s.name}: {s.coupling.mode.value}, {s.n} axes, {s.simulation.duration:g} s simulated")
    click.echo(f"{'axis':<10}{'settling [s]':>14}{'steady err':>14}{'peak err':>14}{'recovery [s]':>14}{'max|tau|':>12}")
    fmt = lambda v, f: "-" if v is None else format(v, f)  # noqa: E731
    for a, tau in zip(data["axes"], data["max_abs_tau"]):
        click.echo(f"{a['name']:<10}{fmt(a['settling_time'], '.4f'):>14}{fmt(a['steady_state_error'], '.3e'):>14}"
                   f"{fmt(a['peak_error'], '.3e'):>14}{fmt(a['recovery_time'], '.4f'):>14}{tau:>12.4g}")
    click.echo(f"sync error (last second): {data['sync_error']:.3e}")
    for path in written:
        click.echo(f"wrote {path}")


@main.command()
def schema() -> None:
    """Print the JSON Schema of the spec format."""
    from .spec.schema import SCHEMA
    click.echo(json.dumps(SCHEMA, indent=2))


if __name__ == "__main__":  # pragma: no cover
    main()
