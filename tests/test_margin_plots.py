"""write_margin_plots: a Bode and a Nyquist PNG per plant of the classical margins, for a real design and
for a loop without crossovers (infinite margins), written whole and the same bytes each run."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ROOT

from syncgen.check.marginplots import write_margin_plots
from syncgen.check.margins import LoopMargins, margins
from syncgen.errors import EnvironmentProblem
from syncgen.spec.loader import load
from syncgen.synthesis.law import design

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def loops():
    d = design(load(ROOT / "specs" / "paper4_tracking.yaml"), emit_c=False)
    return d.spec.name, margins(d)


def assert_png(path):
    data = path.read_bytes()
    assert data.startswith(PNG), path
    assert len(data) > 20_000, (path, len(data))


def test_one_bode_and_one_nyquist_per_plant(loops, tmp_path):
    name, ms = loops
    plants = sorted({m.plant for m in ms})
    assert plants == ["nominal", "simulated_inertia"]           # the spec simulates a scaled inertia
    out = tmp_path / "margins" / "nested"                       # parents are created
    paths = write_margin_plots(name, ms, out)
    expected = sorted(out / f"{name}_{kind}_{plant}.png" for plant in plants for kind in ("bode", "nyquist"))
    assert paths == expected
    assert sorted(out.iterdir()) == expected                    # no temporary file left behind
    for path in paths:
        assert_png(path)


def test_the_same_bytes_each_run(loops, tmp_path):
    name, ms = loops
    nominal = [m for m in ms if m.plant == "nominal"]
    first = [p.read_bytes() for p in write_margin_plots(name, nominal, tmp_path / "a")]
    second = [p.read_bytes() for p in write_margin_plots(name, nominal, tmp_path / "b")]
    assert len(first) == 2 and first == second


def no_crossover(name: str) -> LoopMargins:
    """A loop that never reaches 0 dB nor -180 deg: L = 0.2 / (1 - 0.5 z^-1), no margin is finite."""
    ts = 1e-3
    omega = np.logspace(-1, math.log10(math.pi / ts), 400)
    L = 0.2 / (1.0 - 0.5 * np.exp(-1j * omega * ts))
    S = np.abs(1.0 / (1.0 + L))
    i = int(np.argmax(S))
    return LoopMargins(name, "the torque of " + name, "nominal", ts, gain_margin=math.inf, lower_gain_margin=math.inf,
                       phase_crossover=None, phase_margin=math.inf, gain_crossover=None, delay_margin=math.inf,
                       sensitivity_peak=float(S[i]), sensitivity_peak_at=float(omega[i]), disk_gain_margin=math.inf,
                       disk_phase_margin=math.inf, closure_error=0.0, omega=omega, response=L)


def test_infinite_margins_leave_the_marks_out(tmp_path):
    loop = no_crossover("q1")
    assert math.isinf(loop.delay_margin_samples)
    paths = write_margin_plots("no_crossover", [loop], tmp_path)
    assert [p.name for p in paths] == ["no_crossover_bode_nominal.png", "no_crossover_nyquist_nominal.png"]
    for path in paths:
        assert_png(path)


def test_many_loops(tmp_path):
    loops = [no_crossover(f"q{k}") for k in range(12)]           # over 8: thinner lines, two legend columns
    for path in write_margin_plots("many", loops, tmp_path):
        assert_png(path)


def test_a_file_where_the_folder_should_be(tmp_path):
    (tmp_path / "plots").write_text("not a folder")
    with pytest.raises(EnvironmentProblem, match="cannot write the margin plots into"):
        write_margin_plots("x", [no_crossover("q1")], tmp_path / "plots")
