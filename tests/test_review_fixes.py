"""Defects a review of the session's change found, each with the test that caught it."""

import json
import os
import re
import shutil
import subprocess
import sys

import pytest

from conftest import ROOT

GANTRY = ROOT / "specs" / "gantry2.yaml"


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "syncgen.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=300, cwd=cwd)


def test_csv_never_replaces_a_fifo_or_follows_a_link(tmp_path):
    fifo, target, link = tmp_path / "out.fifo", tmp_path / "target.txt", tmp_path / "out.link"
    os.mkfifo(fifo)
    target.write_text("mine")
    link.symlink_to(target)
    for path in (fifo, link):
        r = run("simulate", GANTRY, "--csv", path)
        assert r.returncode == 3 and "Traceback" not in r.stderr, r.stdout + r.stderr
    assert fifo.is_fifo() and link.is_symlink() and target.read_text() == "mine"


def test_json_output_is_strict_json_even_when_the_run_diverges(tmp_path):
    spec = tmp_path / "stiff.yaml"
    spec.write_text(GANTRY.read_text().replace("coupling_stiffness: 2.0e4", "coupling_stiffness: 1.0e300"))
    def strict(text):
        return json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in JSON output"))
    r = run("verify", spec, "--json")
    assert r.returncode in (0, 1), r.stderr
    report = strict(r.stdout)
    assert any(c["name"] == "simulation.finite" and not c["passed"] for c in report["checks"])
    strict(run("simulate", spec, "--json").stdout)


def test_a_scenario_edit_leaves_the_controller_identical(tmp_path):
    out_a, out_b = tmp_path / "a", tmp_path / "b"
    spec = tmp_path / "gantry2.yaml"
    spec.write_text(GANTRY.read_text().replace("duration: 4", "duration: 5")
                    .replace("sync_error_max: 1.0e-5", "sync_error_max: 2.0e-5"))
    assert run("build", GANTRY, "-o", out_a).returncode == 0
    assert run("build", spec, "-o", out_b).returncode == 0
    for name in ("gantry2.h", "gantry2.c"):
        assert (out_a / "gantry2" / name).read_bytes() == (out_b / "gantry2" / name).read_bytes(), name
    assert (out_a / "gantry2" / "gantry2_sim.c").read_bytes() != (out_b / "gantry2" / "gantry2_sim.c").read_bytes()


def test_build_check_refuses_what_build_refuses(tmp_path):
    foreign = tmp_path / "out" / "gantry2"
    foreign.mkdir(parents=True)
    (foreign / "notes.txt").write_text("mine")
    for args in (("build", GANTRY, "-o", tmp_path / "out"), ("build", GANTRY, "-o", tmp_path / "out", "--check")):
        r = run(*args)
        assert r.returncode == 3 and "not a syncgen build" in r.stderr, r.stdout + r.stderr
    assert (foreign / "notes.txt").read_text() == "mine"


def test_the_verify_report_escapes_the_spec_path(tmp_path):
    hostile = tmp_path / "evil\x1b]0;pwn\x07\nsyncgen: ok.yaml"
    shutil.copy(GANTRY, hostile)
    r = run("verify", hostile)
    assert r.returncode in (0, 1), r.stderr
    assert "\x1b" not in r.stdout and "\x07" not in r.stdout
    assert not re.search(r"^syncgen: ok", r.stdout, re.M)
