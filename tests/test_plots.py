"""`syncgen simulate --plot DIR` writes the four PNG figures and lists them."""

from __future__ import annotations

from pathlib import Path

from click.testing import CliRunner

from syncgen.cli import main

SPEC = Path(__file__).resolve().parents[1] / "specs" / "paper4_coupled_error.yaml"
KINDS = ("errors", "torques", "sync", "positions")


def test_simulate_plot_writes_pngs(tmp_path):
    out = tmp_path / "plots" / "nested"          # parents are created
    result = CliRunner().invoke(main, ["simulate", str(SPEC), "--plot", str(out)])
    assert result.exit_code == 0, result.output
    for kind in KINDS:
        png = out / f"paper4_coupled_error_{kind}.png"
        assert png.is_file(), png
        data = png.read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n"), png
        assert len(data) > 10_000, (png, len(data))
        assert f"wrote {png}" in result.output


def test_plots_are_deterministic(tmp_path):
    runs = []
    for i in range(2):
        out = tmp_path / str(i)
        assert CliRunner().invoke(main, ["simulate", str(SPEC), "--plot", str(out)]).exit_code == 0
        runs.append({p.name: p.read_bytes() for p in out.glob("*.png")})
    assert len(runs[0]) == len(KINDS) and runs[0] == runs[1]
