"""Generated files: golden (committed output is what the generator makes now), deterministic, atomic."""

import json
import shutil
import subprocess
import sys
import zipfile

import pytest

import syncgen
from syncgen.emit import codegen
from syncgen.emit.ctext import real_literal

from conftest import ROOT, SPECS


@pytest.mark.parametrize("spec_path", SPECS, ids=lambda p: p.stem)
def test_generated_folder_is_what_the_generator_makes(spec_path):
    """generated/<name>/ is committed; regenerating it must change no byte (regenerate on purpose
    with `syncgen build SPEC` when the generator changes)."""
    spec = syncgen.load_spec(spec_path)
    stale = syncgen.check_build(spec, ROOT / "generated")
    assert stale == [], f"generated/{spec.name} is stale: {stale}; run syncgen build {spec_path.name}"


def test_every_generated_folder_has_a_spec():
    names = {syncgen.load_spec(p).name for p in SPECS}
    assert {p.name for p in (ROOT / "generated").iterdir() if p.is_dir()} == names


def test_rendering_is_deterministic_and_manifest_records_versions(tmp_path):
    spec = syncgen.load_spec(ROOT / "specs" / "paper4_coupled_error.yaml")
    d = syncgen.design(spec)
    a, b = codegen.render(d), codegen.render(syncgen.design(syncgen.load_spec(ROOT / "specs" / "paper4_coupled_error.yaml")))
    assert a == b
    manifest = json.loads(a["manifest.json"])
    import casadi
    assert manifest["syncgen"] == syncgen.__version__ and manifest["casadi"] == casadi.__version__
    import hashlib
    assert manifest["spec_sha256"] == hashlib.sha256((ROOT / "specs" / "paper4_coupled_error.yaml").read_bytes()).hexdigest()
    for name, digest in manifest["files"].items():
        assert hashlib.sha256(a[name]).hexdigest() == digest
    assert set(a) == {"paper4_coupled_error.h", "paper4_coupled_error.c", "paper4_coupled_error_sim.c", "paper4_coupled_error.mk",
                      "CMakeLists.txt", "manifest.json"}


def test_build_check_lists_stale_files_and_writes_nothing(tmp_path):
    spec_path = ROOT / "specs" / "gantry2.yaml"
    run = lambda *args: subprocess.run([sys.executable, "-m", "syncgen.cli", *args], capture_output=True, text=True)
    r = run("build", str(spec_path), "-o", str(tmp_path), "--check")
    assert r.returncode == 1 and "gantry2.c" in r.stdout and not (tmp_path / "gantry2").exists()
    assert run("build", str(spec_path), "-o", str(tmp_path)).returncode == 0
    assert run("build", str(spec_path), "-o", str(tmp_path), "--check").returncode == 0
    (tmp_path / "gantry2" / "gantry2.c").write_text("/* edited */\n")
    r = run("build", str(spec_path), "-o", str(tmp_path), "--check")
    assert r.returncode == 1 and "gantry2.c" in r.stdout and "gantry2.h" not in r.stdout
    assert (tmp_path / "gantry2" / "gantry2.c").read_text() == "/* edited */\n"


def test_rebuild_replaces_only_what_syncgen_wrote(tmp_path):
    spec = syncgen.load_spec(ROOT / "specs" / "gantry2.yaml")
    target = syncgen.build(spec, tmp_path)
    (target / "gantry2.c").write_text("edited by hand")           # a file syncgen wrote: replaced
    syncgen.build(spec, tmp_path)
    assert (target / "gantry2.c").read_text() != "edited by hand"
    (target / "stray.txt").write_text("x")                        # a file of the user's: the build refuses
    with pytest.raises(syncgen.EnvironmentProblem, match="stray.txt"):
        syncgen.build(spec, tmp_path)
    assert (target / "stray.txt").read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gantry2"]      # no temporary left behind


def test_real_literals():
    assert real_literal(2500.0, "float") == "2500.0f"
    assert real_literal(1e-5, "double") == "1e-05"
    assert real_literal(-0.5, "float") == "(-0.5f)"
    assert real_literal(0.1, "float") == "0.1f"
    assert real_literal(3.0, "double") == "3.0"
    with pytest.raises(ValueError):
        real_literal(float("nan"), "double")


def test_templates_ship_in_the_wheel(tmp_path):
    src = tmp_path / "src"
    for part in ("syncgen", "templates"):
        shutil.copytree(ROOT / part, src / part, ignore=shutil.ignore_patterns("__pycache__"))
    for part in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / part, src / part)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(src)],
                   check=True, capture_output=True)
    wheel = next(tmp_path.glob("syncgen-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for template, _ in codegen.OUTPUTS:
        assert f"syncgen/templates/{template}" in names


def test_a_computed_constant_beyond_float_is_a_spec_error():
    """Every spec value within 1e-12..1e12, yet the law's constants (K phi^(rho-1) Omega C ...) pass
    float's range: refused at design time naming `real`, never `inf.0f` in the C."""
    text = """syncgen: 1
name: fext
sample_time: 1.0e-7
real: float
axes:
  - {name: a, inertia: 1.0e12}
  - {name: b, inertia: 1.0e12}
disturbance_observer: {gain: 1.0e12}
coupling: {mode: coupled_error, matrix: [[1.0e12, 1.0e-12], [1.0e-12, -1.0e12]], alpha: 1.0e12}
simulation: {duration: 1.0e-6, record_interval: 1.0e-6}
control: {C: 1.0e12, law: {type: finite_time, K: 1.0e12, rho: 0.5, boundary_layer: 1.0e-12}, observer_gain: 1.0e12}
"""
    spec = syncgen.loads_spec(text)
    with pytest.raises(syncgen.SpecError, match="beyond the range of float") as err:
        syncgen.design(spec)
    assert err.value.path == "real"
    assert syncgen.design(syncgen.loads_spec(text.replace("real: float", "real: double"))).kernel is not None
    with pytest.raises(ValueError):
        real_literal(1e39, "float")
    assert real_literal(1e39, "double") == "1e+39"
