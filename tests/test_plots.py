"""`syncgen simulate --plot DIR` writes the four PNG figures and lists them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from click.testing import CliRunner

from syncgen.cli import main

SPEC = Path(__file__).resolve().parents[1] / "specs" / "paper4_coupled_error.yaml"
KINDS = ("errors", "torques", "sync", "positions", "velocity")   # velocity: the spec reads encoder counts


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


# -- what the figures show: legends, limits, labels (checked on the figures themselves) -------------

import pytest  # noqa: E402

import syncgen  # noqa: E402
from syncgen.check import plots  # noqa: E402


@pytest.fixture(scope="module", params=["paper4_coupled_control", "dual_arm_sync", "gantry2_task"])
def drawn(request):
    spec = syncgen.load_spec(SPEC.parent / f"{request.param}.yaml")
    result = syncgen.simulate(spec)
    figs = plots.figures(spec, result)
    for fig in figs.values():
        fig.canvas.draw()
    return spec, result, figs


def _labelled(ax):
    return [a for a in ax.lines + ax.collections + ax.patches if a.get_label() and not a.get_label().startswith("_")]


def test_every_labelled_artist_is_in_a_legend(drawn):
    _, _, figs = drawn
    for kind, fig in figs.items():
        for ax in fig.axes:
            labelled = _labelled(ax)
            legend = ax.get_legend()
            shown = {t.get_text() for t in legend.get_texts()} if legend else set()
            missing = [a.get_label() for a in labelled if a.get_label() not in shown]
            assert not missing, (kind, missing)


def test_the_error_band_has_a_legend_entry():
    spec = syncgen.load_spec(SPEC.parent / "paper4_coupled_control.yaml")
    result = syncgen.simulate(spec)
    zoom = plots.figures(spec, result)["errors"].axes[1]
    assert any(t.get_text().startswith("acceptance band ±0.0001 rad") for t in zoom.get_legend().get_texts())


def test_the_zoom_contains_every_value_the_table_reports(drawn):
    spec, result, figs = drawn
    lo, hi = figs["errors"].axes[1].get_ylim()
    reported = [a.steady_state_error for a in result.metrics.axes] + \
        [a.peak_error for a in result.metrics.axes if a.peak_error is not None]
    if spec.acceptance.steady_state_error_max is not None:
        reported.append(spec.acceptance.steady_state_error_max)
    assert all(lo < -v and v < hi for v in reported), (lo, hi, reported)


def test_a_peak_outside_the_data_is_still_inside_the_zoom():
    lo, hi = plots.zoom_limits(np.array([[2e-5, -1e-5]]), [7.5e-5, None])
    assert lo < -7.5e-5 and hi > 7.5e-5


def _overlaps(a, b):
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_event_labels_sit_in_a_band_clear_of_traces_legends_and_each_other(drawn):
    _, _, figs = drawn
    for kind, fig in figs.items():
        renderer = fig.canvas.get_renderer()
        labels = [t for ax in fig.axes for t in ax.texts if t.get_gid() == "event-label"]
        boxes = [t.get_window_extent(renderer) for t in labels]
        for box in boxes:
            for ax in fig.axes:
                assert not _overlaps(box, ax.get_window_extent(renderer)), kind
                if ax.get_legend():
                    assert not _overlaps(box, ax.get_legend().get_window_extent(renderer)), kind
            assert not _overlaps(box, fig._suptitle.get_window_extent(renderer)), kind
        for i, a in enumerate(boxes):
            assert not any(_overlaps(a, b) for b in boxes[i + 1:]), kind
        for ax in fig.axes:       # legends outside the plot area
            if ax.get_legend():
                assert not _overlaps(ax.get_legend().get_window_extent(renderer), ax.get_window_extent(renderer))


def test_many_axes_get_a_colour_map_and_a_legend_that_fits(recwarn):
    """specs/large/web_line32.yaml, 32 rolls: the curves' colours run along a map (not the ten of the default
    cycle, repeated), the legends name the first and the last roll and say how many are between (the sync
    plot has one curve here, max - min), and the constrained layout holds (it warns and gives up when a
    legend is taller than its panel)."""
    spec = syncgen.load_spec(SPEC.parent / "large" / "web_line32.yaml")
    figs = plots.figures(spec, syncgen.simulate(spec))
    for kind, fig in figs.items():
        fig.canvas.draw()
        for ax in fig.axes:
            texts = [t.get_text() for t in ax.get_legend().get_texts()]
            assert len(texts) <= 8 and (kind == "sync" or any("30 more" in t for t in texts)), (kind, texts)
            colours = {tuple(line.get_color()) if not isinstance(line.get_color(), str) else line.get_color()
                       for line in ax.lines if len(line.get_xdata()) > 2 and line.get_linestyle() == "-"}
            assert len(colours) >= 30 or kind == "sync", (kind, len(colours))
    assert not [w for w in recwarn if "constrained_layout" in str(w.message)]
