"""syncgen/spec/rewrite.py: `with_values` sets gains in a spec's text and keeps every other byte
(comments, blank lines, key order, flow and block style, the `description: >` block), writes numbers
PyYAML reads back as numbers, creates missing keys in their mapping's style, and adds a header."""

from __future__ import annotations

import difflib
import subprocess
import sys

import pytest
import yaml

from syncgen.spec import loads
from syncgen.spec.rewrite import with_values

from conftest import ROOT, SPECS

PAPER = (ROOT / "specs" / "paper4_coupled_error.yaml").read_text()


def changed(before: str, after: str) -> tuple[list[str], list[str]]:
    """The lines only in `before` and the lines only in `after`, by difflib."""
    diff = list(difflib.ndiff(before.splitlines(), after.splitlines()))
    return [d[2:] for d in diff if d.startswith("- ")], [d[2:] for d in diff if d.startswith("+ ")]


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
def test_every_spec_loads_with_new_gains_and_only_their_lines_change(path):
    text = path.read_text()
    n = len(loads(text).axes)
    C = [10.0 + 7.25 * k for k in range(n)]
    out = with_values(text, {"control.C": C, "control.observer_gain": 3210.5})
    spec = loads(out)
    assert spec.control.C == pytest.approx(tuple(C))
    assert spec.control.observer_gain == (3210.5,) * n
    removed, added = changed(text, out)
    assert [line.split(":")[0].strip() for line in removed] == ["C", "observer_gain"]
    assert [line.split(":")[0].strip() for line in added] == ["C", "observer_gain"]


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
def test_no_values_give_the_same_bytes(path):
    assert with_values(path.read_text(), {}) == path.read_text()


def test_values_as_they_are_written_give_the_same_bytes():
    same = {"control.C": [250, 100, 250, 330], "control.law.K": 6.5, "control.observer_gain": [2500] * 4,
            "sensors.estimator.bandwidth": 200.0, "simulation.plant.load": [0.01, 0, -0.01, 0]}
    assert with_values(PAPER, same) == PAPER


def test_paper_spec_diff_is_the_changed_keys_and_the_header():
    values = {"control.C": [300, 120, 250, 330], "control.law.K": 8.25, "control.observer_gain": 2600,
              "sensors.estimator.bandwidth": 250}
    out = with_values(PAPER, values, header="tuned by syncgen tune\nfrom paper4_coupled_error.yaml")
    removed, added = changed(PAPER, out)
    assert removed == ["  estimator: {type: observer, bandwidth: 200}",
                       "  C: [250, 100, 250, 330]                     # Table 3, C_z (simulation)",
                       "  law: {type: linear, K: 6.5}                 # Table 3, K_z",
                       "  observer_gain: 2500                         # Table 3, L_z"]
    assert added == ["# tuned by syncgen tune", "# from paper4_coupled_error.yaml",
                     "  estimator: {type: observer, bandwidth: 250}",
                     "  C: [300, 120, 250, 330]                     # Table 3, C_z (simulation)",
                     "  law: {type: linear, K: 8.25}                # Table 3, K_z",
                     "  observer_gain: 2600                         # Table 3, L_z"]
    assert out.splitlines()[:3] == ["# tuned by syncgen tune", "# from paper4_coupled_error.yaml", "syncgen: 1"]
    spec = loads(out)
    assert spec.control.law.gain == (8.25,) * 4 and spec.sensors.bandwidth == (250,) * 4
    assert spec.description == loads(PAPER).description


def test_folded_description_and_multiline_flow_maps_survive():
    out = with_values(PAPER, {"control.C": 1, "simulation.plant.viscous": 3.0e-3})
    start = PAPER.index("description: >")
    assert out[start:PAPER.index("sample_time")] == PAPER[start:PAPER.index("sample_time")]
    assert "  plant: {inertia_scale: [1.2, 0.85, 1.3, 0.9], viscous: 0.003, coulomb: 0.02,\n" \
           "          coupling_stiffness: 0.05," in out


@pytest.mark.parametrize("value, text", [
    (6.5, "6.5"), (250, "250"), (250.0, "250"), (0.000125, "0.000125"), (1.25e-5, "1.25e-5"),
    (1e-5, "1.0e-5"), (1e6, "1.0e+6"), (123456789, "1.23457e+8"), (2 / 3, "0.666667"),
    (-3.5e-7, "-3.5e-7"), (1e300, "1.0e+300"), (100000, "100000"), (0, "0")])
def test_numbers_have_6_digits_and_read_back_as_numbers(value, text):
    out = with_values("a: {b: 1}\n", {"a.b": value})
    assert out == f"a: {{b: {text}}}\n"
    got = yaml.safe_load(out)["a"]["b"]
    assert isinstance(got, (int, float)) and not isinstance(got, bool)
    assert got == pytest.approx(value, rel=5e-6, abs=0)


def test_every_written_number_reads_back_as_a_number_with_pyyaml():
    values = [1.0e-12, 2.5e-9, 7.0e-5, 0.5, 1, 12345.6, 999999.9, 1.0e7, 3.0e11]
    out = with_values(PAPER, {"control.C": values[:4], "control.observer_gain": values[4:8],
                              "control.law.K": values[8]})
    control = yaml.safe_load(out)["control"]
    for got in control["C"] + control["observer_gain"] + [control["law"]["K"]]:
        assert isinstance(got, (int, float)), got


def test_equal_entries_are_one_scalar_unequal_a_flow_list():
    assert with_values("C: 1\n", {"C": [5, 5.0, 5]}) == "C: 5\n"
    assert with_values("C: 1\n", {"C": [5.0000001, 5]}) == "C: 5\n"        # equal at 6 digits
    assert with_values("C: 1\n", {"C": (5, 6)}) == "C: [5, 6]\n"
    assert with_values("C: [1, 2]\n", {"C": [7]}) == "C: 7\n"


def test_end_of_line_comment_keeps_its_column_where_there_is_room():
    text = "control:\n  C: 5          # slope\n  K: 2 # gain\n"
    assert with_values(text, {"control.C": 12.5}) == "control:\n  C: 12.5       # slope\n  K: 2 # gain\n"
    assert with_values(text, {"control.K": 2.25}) == "control:\n  C: 5          # slope\n  K: 2.25 # gain\n"
    long = with_values(text, {"control.C": [1, 2, 3, 4]})
    assert long.splitlines()[1] == "  C: [1, 2, 3, 4] # slope"


def test_missing_key_in_a_block_mapping_is_a_block_entry_at_its_end():
    text = (ROOT / "specs" / "paper4_coupled_control.yaml").read_text()
    out = with_values(text, {"control.sync.C": [5, 50, 50, 50], "control.sync.observer_gain": 3000})
    assert ("  observer_gain: 2500                         # Table 3, L_z\n"
            "  sync:\n    C: [5, 50, 50, 50]\n    observer_gain: 3000\nsimulation:\n") in out
    spec = loads(out)
    assert spec.sync.C == (5, 50, 50, 50) and spec.sync.observer_gain == (3000,) * 4
    assert spec.sync.law == spec.control.law          # absent keys copy the tracking loop


def test_missing_top_level_section_is_added_at_the_end():
    out = with_values(PAPER, {"disturbance_observer.gain": 2500})
    assert out == PAPER + "disturbance_observer:\n  gain: 2500\n"
    assert loads(out).dob_gain == (2500,) * 4


def test_missing_key_in_a_flow_mapping_is_a_flow_entry():
    text = (ROOT / "specs" / "paper4_slow_coupled_control.yaml").read_text()
    out = with_values(text, {"control.sync.C": 40, "control.sync.law.K": [30, 31, 32, 33],
                             "control.sync.observer_gain": 2800})
    assert "  sync: {C: 40, law: {type: linear, K: [30, 31, 32, 33]}, observer_gain: 2800}\n" in out
    spec = loads(out)
    assert spec.sync.C == (40,) * 4 and spec.sync.law.gain == (30, 31, 32, 33)
    assert spec.sync.observer_gain == (2800,) * 4
    assert with_values("a: {}\n", {"a.b.c": 1}) == "a: {b: {c: 1}}\n"
    assert with_values("a: {x: 1}  # c\n", {"a.y": 2}) == "a: {x: 1, y: 2}  # c\n"


def test_nested_flow_sensors_and_multiline_flow_map():
    text = (ROOT / "specs" / "gantry2.yaml").read_text()
    out = with_values(text, {"sensors.estimator.bandwidth": 350.5, "simulation.plant.coulomb": 12})
    assert "estimator: {type: observer, bandwidth: 350.5}}" in out
    assert loads(out).sensors.bandwidth == (350.5,) * 2
    assert loads(out).simulation.plant.coulomb == (12,) * 2


def test_null_and_empty_values_and_block_sequences_are_replaced():
    assert with_values("a:\n  C:\n  K: 1\n", {"a.C": 3}) == "a:\n  C: 3\n  K: 1\n"
    assert with_values("a:\n  C:   # x\n  K: 1\n", {"a.C": 3}) == "a:\n  C: 3   # x\n  K: 1\n"
    assert with_values("a:\n  C: ~\n", {"a.C": 3}) == "a:\n  C: 3\n"
    assert with_values("a:\n  s: ~\n  t: 1\n", {"a.s.C": 3}) == "a:\n  s:\n    C: 3\n  t: 1\n"
    assert with_values("a: {s: null}\n", {"a.s.C": 3}) == "a: {s: {C: 3}}\n"
    assert with_values("a:\n  C:\n    - 1\n    - 2   # x\nb: 1\n", {"a.C": [3, 4]}) == "a:\n  C: [3, 4]   # x\nb: 1\n"
    assert with_values("a:\n  C:\n", {"a.K": 2}) == "a:\n  C:\n  K: 2\n"


def test_quoted_values_and_keys():
    assert with_values('"a": {"b": "1"}\n', {"a.b": 2}) == '"a": {"b": 2}\n'


def test_a_path_through_a_non_mapping_is_a_value_error_naming_it():
    with pytest.raises(ValueError, match=r"control\.law\.K\.x: control\.law\.K is not a mapping"):
        with_values(PAPER, {"control.law.K.x": 1})
    with pytest.raises(ValueError, match=r"axes\.inertia: axes is not a mapping"):
        with_values(PAPER, {"axes.inertia": 1})
    with pytest.raises(ValueError, match=r"control\.law: is a mapping"):
        with_values(PAPER, {"control.law": 1})
    with pytest.raises(ValueError, match="the document is not a mapping"):
        with_values("- 1\n", {"a": 1})
    with pytest.raises(ValueError, match="not a dotted key path"):
        with_values(PAPER, {"control..C": 1})


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "5", True, [], [1, "x"], None])
def test_values_that_are_not_finite_numbers_are_refused(bad):
    with pytest.raises(ValueError, match="control.C"):
        with_values(PAPER, {"control.C": bad})


def test_header_goes_before_everything():
    assert with_values("syncgen: 1\n", {}, header="tuned") == "# tuned\nsyncgen: 1\n"
    assert with_values("# old\nsyncgen: 1\n", {}, header="one\ntwo") == "# one\n# two\n# old\nsyncgen: 1\n"
    assert with_values("\ufeffsyncgen: 1\n", {}, header="x") == "\ufeff# x\nsyncgen: 1\n"
    out = with_values(PAPER, {"control.C": 300}, header="tuned\n")
    assert out.startswith("# tuned\nsyncgen: 1\n") and loads(out).control.C == (300,) * 4


def test_crlf_line_endings_are_kept():
    text = PAPER.replace("\n", "\r\n")
    out = with_values(text, {"control.C": 3, "disturbance_observer.gain": 2500}, header="h")
    assert out == with_values(PAPER, {"control.C": 3, "disturbance_observer.gain": 2500}, header="h").replace("\n", "\r\n")
    assert loads(out).control.C == (3,) * 4


def test_module_imports_no_casadi_jinja2_or_matplotlib():
    code = ("import importlib.util, sys\n"
            f"s = importlib.util.spec_from_file_location('rewrite', {str(ROOT / 'syncgen/spec/rewrite.py')!r})\n"
            "s.loader.exec_module(importlib.util.module_from_spec(s))\n"
            "print(sorted(m for m in ('casadi', 'jinja2', 'matplotlib', 'numpy') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
