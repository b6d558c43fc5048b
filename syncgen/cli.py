"""The `syncgen` command: flags in, one library call, exit status out.

Exit status: 0 all good; 1 a check failed (verify, build --check); 2 the spec cannot be built;
3 an environment problem (no C compiler where one is needed).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import click

from . import api
from .errors import EnvironmentProblem, SyncgenError
from .spec.loader import load
from .toolchain.cc import CompileError
from .toolchain.target import summary as target_summary
from .version import __version__


def _finite(value):
    """`value` with every non-finite float as None: JSON has no NaN or infinity (a diverged run has them)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def _json(value) -> str:
    return json.dumps(_finite(value), indent=2, allow_nan=False)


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
@click.argument("spec", type=click.Path(path_type=Path))
@click.option("-o", "--out", "out_dir", default="generated", show_default=True,
              type=click.Path(path_type=Path), help="Folder to write <name>/ into.")
@click.option("--check", is_flag=True, help="Write nothing; exit 1 listing the files a build would change.")
@click.option("--fmu", is_flag=True, help="Also write <name>.fmu, the controller as an FMI 2.0 co-simulation FMU "
                                          "(needs a C compiler and the fmpy package's FMI headers).")
def build(spec: Path, out_dir: Path, check: bool, fmu: bool) -> None:
    """Generate the C controller, simulation, CMakeLists.txt and manifest for SPEC."""
    s = _run(False, lambda: load(spec))
    if check:
        if out_dir.exists() and not out_dir.is_dir():      # a build would fail there: not "stale"
            _fail(EnvironmentProblem(f"cannot check the build in {out_dir}: it exists and is not a folder"), False)
        stale = _run(False, lambda: api.check_build(s, out_dir, fmu=fmu))
        for name in stale:
            click.echo(f"stale: {out_dir / s.name / name}")
        if stale:
            sys.exit(1)
        click.echo(f"up to date: {out_dir / s.name}")
        return
    def waiting() -> None:
        click.echo(f"syncgen: waiting for another build into {out_dir} to finish", err=True)
    target = _run(False, lambda: api.build(s, out_dir, on_wait=waiting, fmu=fmu))
    manifest = json.loads((target / "manifest.json").read_text())
    click.echo(f"wrote {target}/ ({', '.join(sorted(manifest['files']) + ['manifest.json'])})")
    click.echo(f"step: {manifest['step_operations']} arithmetic operations, "
               f"{manifest['step_other_operations']} other operations")
    if fmu:
        click.echo(f"wrote {target / (s.name + '.fmu')}: FMI 2.0 co-simulation; communication steps must be "
                   f"integer multiples of {s.sample_time:g} s")
    footprint = target_summary(target)      # None (silent) without the cross compiler
    if footprint:
        click.echo(footprint)


@main.command()
@click.argument("spec", type=click.Path(path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="The report as JSON.")
@click.option("--sweep", default=0, type=click.IntRange(min=0), metavar="N",
              help="Also run N Monte Carlo simulations over the spec's simulation.uncertainty ranges.")
@click.option("--seed", type=click.IntRange(min=0), help="Seed of the sweep (default: the spec's).")
@click.option("--scheduler", metavar="ADDRESS",
              help="Run the sweep (and the gain map) on this Dask cluster: a scheduler address "
                   "(tcp://host:8786) or a scheduler file.")
@click.option("--plot", "plot_dir", type=click.Path(path_type=Path),
              help="Write the Bode and Nyquist plots of every loop, and the pass/fail map over the spec's "
                   "sweep.map gains (PNG), into this folder.")
def verify(spec: Path, as_json: bool, sweep: int, seed: int | None, scheduler: str | None,
           plot_dir: Path | None) -> None:
    """Check SPEC's design: conditioning, stability certificate, compiled C, C vs CasADi,
    simulation against acceptance, fault tolerance, robustness."""
    s = _run(as_json, lambda: load(spec))
    options = {"sweep": sweep, "seed": seed, "scheduler": scheduler, "plot_dir": plot_dir}
    if sweep and not as_json:
        with click.progressbar(length=sweep, label=f"sweep: {sweep} runs", file=sys.stderr) as bar:
            report = _run(as_json, lambda: api.verify(s, progress=bar.update, **options))
    else:
        report = _run(as_json, lambda: api.verify(s, **options))
    click.echo(_json(report.as_dict()) if as_json else report.text())
    sys.exit(0 if report.passed else 1)


@main.command()
@click.argument("spec", type=click.Path(path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="The metrics as JSON.")
@click.option("--plot", "plot_dir", type=click.Path(path_type=Path),
              help="Write PNG plots (errors, torques, sync error) into this folder.")
@click.option("--csv", "csv_path", type=click.Path(path_type=Path), help="Write the simulated trace as CSV.")
def simulate(spec: Path, as_json: bool, plot_dir: Path | None, csv_path: Path | None) -> None:
    """Run SPEC's compiled validation simulation and print its metrics."""
    from .check import simulate as sim

    s = _run(as_json, lambda: load(spec))
    _run(as_json, lambda: sim.check_outputs(csv_path, plot_dir))     # before the run, not after it
    result = _run(as_json, lambda: api.simulate(s))
    written = []
    if plot_dir:                 # first: it makes the folder, which may be the trace's
        from .check.plots import plot_all
        written += _run(as_json, lambda: plot_all(s, result, plot_dir))
    if csv_path:
        written.append(_run(as_json, lambda: sim.write_csv(result, csv_path)))
    if as_json:
        click.echo(_json(result.as_dict(s)))
        return
    click.echo(sim.report_text(s, result))
    for path in written:
        click.echo(f"wrote {path}")


@main.command()
@click.argument("spec", type=click.Path(path_type=Path))
@click.option("-o", "--out", "out_path", required=True, type=click.Path(path_type=Path),
              help="The HTML file to write (self-contained: plots inline, no network, no JavaScript).")
@click.option("--sweep", default=0, type=click.IntRange(min=0), metavar="N",
              help="Also run N Monte Carlo simulations over the spec's simulation.uncertainty ranges.")
@click.option("--seed", type=click.IntRange(min=0), help="Seed of the sweep (default: the spec's).")
def report(spec: Path, out_path: Path, sweep: int, seed: int | None) -> None:
    """Write one HTML page of SPEC: the spec, every verify check (failing first), the simulation's
    plots, the sweep, the generated C API. Exit 0 when written, whatever the verdicts."""
    s = _run(False, lambda: load(spec))
    if sweep:
        with click.progressbar(length=sweep, label=f"sweep: {sweep} runs", file=sys.stderr) as bar:
            path, checks = _run(False, lambda: api.report(s, out_path, sweep=sweep, seed=seed, progress=bar.update))
    else:
        path, checks = _run(False, lambda: api.report(s, out_path, seed=seed))
    failed = sum(not c.passed for c in checks.checks)
    click.echo(f"wrote {path}: " + (f"{failed} of {len(checks.checks)} checks FAILED" if failed
                                     else f"all {len(checks.checks)} checks passed"))


@main.command()
@click.argument("spec", type=click.Path(path_type=Path))
@click.option("--bandwidth", type=click.FloatRange(min=0, min_open=True), metavar="HZ",
              help="The closed-loop bandwidth (-3 dB of the reference response) of every coordinate.")
@click.option("--settling-time", type=click.FloatRange(min=0, min_open=True), metavar="S",
              help="The 2% settling time of every axis instead.")
@click.option("--sync-bandwidth", type=click.FloatRange(min=0, min_open=True), metavar="HZ",
              help="The bandwidth of the difference coordinates (modes sync, task_sync, coupled_control).")
@click.option("-o", "--out", "out_path", type=click.Path(path_type=Path),
              help="Write the tuned spec here (default: standard output).")
def tune(spec: Path, bandwidth: float | None, settling_time: float | None, sync_bandwidth: float | None,
         out_path: Path | None) -> None:
    """Choose SPEC's gains (C, K, the observers, the estimator) for a bandwidth or a settling time, verify
    them, and write the spec with only its gains changed. Exit 1 if infeasible, naming the limit."""
    from .check.simulate import write_file
    from .check.tune import summary

    if (bandwidth is None) == (settling_time is None):
        raise click.UsageError("give one of --bandwidth HZ or --settling-time S")
    s = _run(False, lambda: load(spec))
    text = _run(False, lambda: spec.read_bytes().decode("utf-8"))
    tuned = _run(False, lambda: api.tune(s, text, bandwidth, settling_time, sync_bandwidth))
    if out_path is None:
        click.echo(tuned.text, nl=False)
        click.echo(summary(tuned), err=True)
        return
    _run(False, lambda: write_file(out_path, tuned.text.encode("utf-8"), "the tuned spec to"))
    click.echo(summary(tuned))
    click.echo(f"wrote {out_path}")


@main.command()
def schema() -> None:
    """Print the JSON Schema of the spec format."""
    from .spec.schema import SCHEMA
    click.echo(json.dumps(SCHEMA, indent=2))


if __name__ == "__main__":  # pragma: no cover
    main()
