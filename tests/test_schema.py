"""The published JSON Schema is the loader's first gate, and its errors speak YAML paths."""

import copy

import pytest

import syncgen
from syncgen.spec import schema
from syncgen import spec
from syncgen.spec.yamlload import load_yaml

from conftest import ROOT, SPECS

PAPER = ROOT / "specs" / "paper4_coupled_error.yaml"


@pytest.mark.parametrize("path", SPECS + sorted((ROOT / "tests" / "client" / "specs").glob("*.yaml")),
                         ids=lambda p: p.stem)
def test_every_example_passes_the_schema(path):
    assert spec.schema_problem(load_yaml(path.read_bytes())[0]) is None


def test_schema_problems_are_yaml_paths():
    tree = load_yaml(PAPER.read_bytes())[0]
    bad = copy.deepcopy(tree)
    bad["axes"][2]["inertia"] = -1
    assert spec.schema_problem(bad)[0] == "axes[2].inertia"
    bad = copy.deepcopy(tree)
    bad["simulation"]["plant"]["viscoos"] = 1
    assert spec.schema_problem(bad)[0] == "simulation.plant"
    bad = copy.deepcopy(tree)
    bad["control"]["law"] = {"type": "linear"}
    assert spec.schema_problem(bad)[0] == "control.law"


def test_the_loader_refuses_what_the_schema_refuses(monkeypatch):
    """A schema stricter than the reader (here: a 10-character description) is enforced by loads,
    with the path and line of the value."""
    strict = copy.deepcopy(schema.SCHEMA)
    strict["properties"]["description"]["maxLength"] = 10
    monkeypatch.setattr(schema, "SCHEMA", strict)
    with pytest.raises(syncgen.SpecError) as err:
        syncgen.load_spec(PAPER)
    assert err.value.path == "description" and err.value.line == 3
    assert "does not match the spec schema" in err.value.message


def test_semantic_message_wins_where_the_reader_refuses_too():
    with pytest.raises(syncgen.SpecError) as err:
        syncgen.loads_spec(PAPER.read_text().replace("inertia: 1.0e-3", "inertia: -1", 1))
    assert err.value.message == "must be > 0, got -1" and err.value.path == "axes[0].inertia"


def test_the_sensors_section_is_in_the_schema():
    tree = load_yaml(PAPER.read_bytes())[0]
    tree["sensors"] = {"counts_per_unit": 14016, "counter_bits": [16, 32, 16, 32], "direction": -1,
                       "estimator": {"type": "pll", "bandwidth": 400}}
    tree.setdefault("acceptance", {}).update(torque_ripple_max=0.2, saturation_max=0.05, velocity_error_max=0.1)
    assert spec.schema_problem(tree) is None
    for key, value, path in (("counter_bits", 24, "sensors.counter_bits"), ("direction", 0, "sensors.direction"),
                             ("estimator", {"type": "kalman", "bandwidth": 1}, "sensors.estimator.type")):
        bad = copy.deepcopy(tree)
        bad["sensors"][key] = value
        assert spec.schema_problem(bad)[0] == path
    bad = copy.deepcopy(tree)
    bad["simulation"]["sensors"] = {"encoder_counts_per_rad": 14016}      # the old form is gone
    assert spec.schema_problem(bad)[0] == "simulation"
    bad = copy.deepcopy(tree)
    bad["acceptance"]["saturation_max"] = 2
    assert spec.schema_problem(bad)[0] == "acceptance.saturation_max"
