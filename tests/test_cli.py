"""The CLI contract: commands, exit codes, JSON output."""

import json
import os
import subprocess
import sys

from conftest import ROOT

SPEC = ROOT / "specs" / "paper4_coupled_error.yaml"


def run(*args, env=None):
    return subprocess.run([sys.executable, "-m", "syncgen.cli", *map(str, args)], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, timeout=300)


def test_build_writes_the_contract_files(tmp_path):
    r = run("build", SPEC, "-o", tmp_path)
    assert r.returncode == 0, r.stderr
    assert "arithmetic operations" in r.stdout
    assert sorted(p.name for p in (tmp_path / "paper4_coupled_error").iterdir()) == [
        "CMakeLists.txt", "manifest.json", "paper4_coupled_error.c", "paper4_coupled_error.h", "paper4_coupled_error.mk",
        "paper4_coupled_error_sim.c"]


def test_verify_json_and_exit_codes(tmp_path):
    r = run("verify", SPEC, "--json")
    assert r.returncode == 0, r.stdout + r.stderr
    data = json.loads(r.stdout)
    assert data["passed"] is True
    assert {"name", "value", "threshold", "passed", "path"} <= set(data["checks"][0])
    strict = tmp_path / "strict.yaml"
    strict.write_text(SPEC.read_text().replace("settling_time_max: 1.5", "settling_time_max: 0.1"))
    r = run("verify", strict)
    assert r.returncode == 1
    assert "FAIL  acceptance.settling_time.q1" in r.stdout


def test_simulate_json_metrics_shape():
    r = run("simulate", SPEC, "--json")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    assert [a["name"] for a in m["axes"]] == ["q1", "q2", "q3", "q4"]
    for a in m["axes"]:
        assert {"name", "settling_time", "steady_state_error", "peak_error"} <= set(a)
        assert a["peak_error"] is None           # no event in this spec
    assert isinstance(m["sync_error"], float)


def test_simulate_sine_has_null_settling_time():
    m = json.loads(run("simulate", ROOT / "specs" / "paper4_coupled_error_sine.yaml", "--json").stdout)
    assert all(a["settling_time"] is None for a in m["axes"])


def test_simulate_with_event_reports_peak_error():
    m = json.loads(run("simulate", ROOT / "specs" / "paper4_coupled_control.yaml", "--json").stdout)
    assert all(a["peak_error"] is not None and a["peak_error"] > 0 for a in m["axes"])


def test_invalid_spec_exit_2_plain_and_json(tmp_path):
    bad = tmp_path / "bad.yaml"
    text = SPEC.read_text()
    assert "inertia: 1.0e-3," in text
    bad.write_text(text.replace("inertia: 1.0e-3,", "inertia: -1,", 1))
    line = 1 + text.splitlines().index(next(ln for ln in text.splitlines() if "inertia: 1.0e-3," in ln))
    r = run("build", bad, "-o", tmp_path / "out")
    assert r.returncode == 2 and "axes[0].inertia: must be > 0, got -1" in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "out").exists()
    r = run("simulate", bad, "--json")
    assert r.returncode == 2
    err = json.loads(r.stdout)
    assert err["path"] == "axes[0].inertia" and err["line"] == line


def test_no_compiler_is_exit_3():
    r = run("simulate", SPEC, env={"CC": "/nonexistent/cc"})
    assert r.returncode == 3 and "C compiler" in r.stderr and "Traceback" not in r.stderr
    r = run("verify", SPEC, "--json", env={"CC": "/nonexistent/cc"})
    assert r.returncode == 3 and json.loads(r.stdout)["exit_code"] == 3


def test_schema_is_json_and_names_the_spec_keys():
    r = run("schema")
    schema = json.loads(r.stdout)
    assert set(schema["required"]) == {"syncgen", "name", "sample_time", "axes", "coupling", "control"}
    assert "acceptance" in schema["properties"]


def test_every_example_spec_validates_against_the_published_schema():
    import jsonschema

    from syncgen.spec.yamlload import load_yaml     # YAML 1.2 numbers (PyYAML alone reads 2.0e4 as a string)

    schema = json.loads(run("schema").stdout)
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    specs = sorted((ROOT / "specs").glob("*.yaml")) + sorted((ROOT / "tests" / "client" / "specs").glob("*.yaml"))
    for path in specs:
        errors = list(validator.iter_errors(load_yaml(path.read_bytes())[0]))
        assert not errors, f"{path.name}: {[e.message for e in errors]}"
    bad = load_yaml(SPEC.read_bytes())[0]
    bad["axes"][0]["inertai"] = 1
    assert list(validator.iter_errors(bad))
