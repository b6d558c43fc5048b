"""What a new user meets first: output paths that cannot be written, a compiler that is not there,
the Python API misused, task modes' sync error and units, all answered by one clear line, never a
traceback (DESIGN.md, CLI contract: exit 3 an environment problem)."""

import dataclasses
import importlib
import json
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import pytest

import syncgen
from syncgen.check import metrics
from syncgen.check import simulate as sim
from syncgen.errors import EnvironmentProblem
from syncgen.spec.model import TaskCoordinate

from conftest import ROOT

verify_module = importlib.import_module("syncgen.check.verify")
SPEC = ROOT / "specs" / "gantry2.yaml"
GANTRY_TASK = ROOT / "specs" / "gantry2_task.yaml"


def run(*args, env=None, user=None):
    cmd = [sys.executable, "-m", "syncgen.cli", *map(str, args)]
    if user is not None:
        cmd = ["setpriv", f"--reuid={user}", f"--regid={user}", "--clear-groups"] + cmd
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=ROOT,
                          env={**os.environ, **(env or {})})


def one_line_exit_3(r, as_json=False):
    assert r.returncode == 3, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stdout + r.stderr
    if as_json:
        err = json.loads(r.stdout)
        assert err["exit_code"] == 3 and err["error"]
        return err["error"]
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("syncgen: error: "), r.stderr
    return lines[0]


# -- 1. --csv / --plot where nothing can be written -------------------------------------------------

@pytest.mark.parametrize("as_json", [False, True])
def test_csv_in_a_missing_folder_or_under_a_file_is_exit_3(tmp_path, as_json):
    afile = tmp_path / "a_file"
    afile.write_text("keep\n")
    flags = ["--json"] if as_json else []
    for csv in ("/missing/dir/x.csv", afile / "x.csv"):
        msg = one_line_exit_3(run("simulate", SPEC, "--csv", csv, *flags), as_json)
        assert str(csv) in msg
    msg = one_line_exit_3(run("simulate", SPEC, "--plot", afile / "plots", *flags), as_json)
    assert "plots" in msg
    assert afile.read_text() == "keep\n" and sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_csv_and_plot_under_proc_are_exit_3():
    """/proc refuses new files even to root: an honest unwritable folder in a root test run."""
    one_line_exit_3(run("simulate", SPEC, "--csv", "/proc/syncgen-x.csv"))
    one_line_exit_3(run("simulate", SPEC, "--plot", "/proc/syncgen-plots", "--json"), as_json=True)


@pytest.mark.skipif(os.geteuid() != 0 or shutil.which("setpriv") is None,
                    reason="needs root and setpriv to run the CLI as an unprivileged user")
def test_read_only_folder_as_an_unprivileged_user_is_exit_3_and_left_empty():
    root = tempfile.mkdtemp(prefix="syncgen-ro-")
    try:
        os.chmod(root, 0o755)
        ro = os.path.join(root, "ro")
        os.mkdir(ro, 0o555)
        os.chmod(ro, 0o555)                  # owned by root: read-only for nobody
        env = {"MPLCONFIGDIR": root, "HOME": root}
        for args in (["--csv", f"{ro}/x.csv"], ["--plot", ro], ["--plot", f"{ro}/sub"], ["--json", "--csv", f"{ro}/x"]):
            r = run("simulate", SPEC, *args, env=env, user=65534)
            msg = one_line_exit_3(r, as_json="--json" in args)
            assert "not writable" in msg, msg
            assert os.listdir(ro) == []
    finally:
        shutil.rmtree(root, ignore_errors=True)


def test_a_failed_write_leaves_nothing_half_written(tmp_path):
    with pytest.raises(EnvironmentProblem, match="cannot write"):
        sim.write_file(tmp_path / "missing" / "x.csv", b"data")
    target = tmp_path / "busy"
    (target / "inside").mkdir(parents=True)           # a folder that a file cannot replace
    with pytest.raises(EnvironmentProblem, match="busy"):
        sim.write_file(target, b"data")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["busy"] and os.listdir(target) == ["inside"]


# -- 2. -o / --plot naming a file -------------------------------------------------------------------

def test_build_into_a_file_or_a_link_to_one_is_exit_3_and_leaves_it(tmp_path):
    afile = tmp_path / "out.txt"
    afile.write_text("mine\n")
    link = tmp_path / "link"
    link.symlink_to(afile)
    for out in (afile, link):
        for extra in ([], ["--check"]):
            r = run("build", SPEC, "-o", out, *extra)
            msg = one_line_exit_3(r)
            assert str(out) in msg and "Usage" not in r.stderr
    assert afile.read_text() == "mine\n" and link.is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "out.txt"]


def test_simulate_plot_into_a_file_is_exit_3(tmp_path):
    afile = tmp_path / "plots"
    afile.write_text("mine\n")
    msg = one_line_exit_3(run("simulate", SPEC, "--plot", afile))
    assert "not a folder" in msg
    assert afile.read_text() == "mine\n"


# -- 5. the compiler $CC names ----------------------------------------------------------------------

def test_a_missing_cc_is_named():
    r = run("verify", SPEC, env={"CC": "nonexistent_cc"})
    msg = one_line_exit_3(r)
    assert "nonexistent_cc" in msg and "$CC" in msg


# -- 8. syncgen.load(...).step with arrays of the wrong length -------------------------------------

def test_step_with_a_wrong_length_names_the_argument(tmp_path):
    target = syncgen.build(syncgen.load_spec(SPEC), tmp_path)
    ctl = syncgen.load(target)
    z = np.zeros(2)
    assert ctl.step(z, z, [0.1, 0.1], z)[0] == 0
    with pytest.raises(ValueError, match=r"dq has 3 values.*expected 2"):
        ctl.step(z, np.zeros(3), z, z)
    with pytest.raises(ValueError, match=r"ref has 1 value\b.*expected 2"):
        ctl.step(z, z, 0.5, z)
    with pytest.raises(TypeError, match=r"dref must be 2 numbers"):
        ctl.step(z, z, z, ["a", "b"])


# -- 3. and 4. the sync error of the task modes, per task coordinate, in their units ----------------

def _gantry_in_metres():
    """gantry2_task with linear axes and named task coordinates: position in m, skew (h = q_l - q_r) in m."""
    spec = syncgen.load_spec(GANTRY_TASK)
    axes = tuple(dataclasses.replace(a, motion="linear") for a in spec.axes)
    task = dataclasses.replace(spec.task, coordinates=(TaskCoordinate("x", "m"), TaskCoordinate("skew", "m")))
    return dataclasses.replace(spec, axes=axes, task=task)


def test_task_sync_is_the_difference_rows_of_T():
    T = np.array([[0.5, 0, 0.5, 0], [0, 0.5, 0, 0.5], [1, 0, -1, 0], [0, 1, 0, -1]])
    sync = metrics.task_sync(T, ["xa", "ya", "xb", "yb"], ["m", "m", "m", "m"])
    assert sync.names == ("xa - xb", "ya - yb") and sync.units == ("m", "m") and sync.indices == (2, 3)
    t = np.linspace(0, 2, 201)
    e = np.zeros((t.size, 4))
    e[:, 0], e[:, 2] = 1e-3, 1e-3                 # both arms off by the same: nothing to synchronize
    e[:, 1] = 2e-6
    m = metrics.compute(t, e, ["a1", "a2", "b1", "b2"], False, None, [0] * 4, units=["m"] * 4, sync=sync,
                        coordinates=["xa", "ya", "xb", "yb"])
    assert m.sync_components == (0.0, 2e-6) and m.sync_error == 2e-6
    d = m.as_dict()
    assert d["sync_error"] == 2e-6 and d["sync_error_unit"] == "m"
    assert [c["name"] for c in d["task_coordinates"]] == ["xa", "ya", "xb", "yb"]
    assert {"name", "settling_time", "steady_state_error", "peak_error"} <= set(d["axes"][0])
    # plain task mode (no T): no sync error
    none = metrics.compute(t, e, ["a1", "a2", "b1", "b2"], False, None, [0] * 4,
                           sync=metrics.task_sync(None, ["xa", "ya", "xb", "yb"], [""] * 4), coordinates=list("abcd"))
    assert none.sync_error is None and none.as_dict()["sync_error"] is None


def test_config_modes_keep_the_spread_and_mixed_units_are_said():
    t = np.linspace(0, 2, 11)
    e = np.tile([1e-3, -1e-3], (t.size, 1))
    m = metrics.compute(t, e, ["x", "c"], False, None, [0, 0], units=["m", "rad"])
    assert m.sync_error == 2e-3 and m.as_dict()["sync_error_definition"] == "max_k e_k - min_k e_k"
    assert m.as_dict()["sync_error_unit"].startswith("mixed") and m.as_dict()["task_coordinates"] is None


def test_plain_task_mode_reports_no_sync_error_and_verify_says_the_limit_does_not_apply():
    spec = _gantry_in_metres()
    r = syncgen.simulate(spec)
    assert r.metrics.sync_error is None and r.metrics.as_dict()["sync_error"] is None
    assert [a.coordinate for a in r.metrics.axes] == ["x", "skew"]
    text = sim.report_text(spec, r)
    assert "sync error: none" in text and "rad" not in text and "N m" not in text
    assert "800 N" in text and " m" in text
    limited = dataclasses.replace(spec, acceptance=dataclasses.replace(spec.acceptance, sync_error_max=1e-3))
    checks = verify_module._simulated(syncgen.design(limited), r)
    sync = [c for c in checks if c.name.startswith("acceptance.sync_error")]
    assert len(sync) == 1 and not sync[0].passed and sync[0].value == "not applicable"
    assert "synchronizes no coordinates" in sync[0].detail


def test_plain_task_cli_json_sync_error_is_null():
    r = run("simulate", GANTRY_TASK, "--json")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    assert m["sync_error"] is None and [c["name"] for c in m["task_coordinates"]] == ["position", "skew"]


def test_unnamed_task_coordinates_are_h1_h2():
    spec = syncgen.load_spec(ROOT / "specs" / "arm2_circle.yaml")
    spec = dataclasses.replace(spec, task=dataclasses.replace(spec.task, coordinates=()))
    assert sim.coordinates(spec) == (["h1", "h2"], ["", ""])


def test_plots_label_linear_axes_and_task_coordinates_in_their_units():
    from syncgen.check.plots import figures
    spec = _gantry_in_metres()
    figs = figures(spec, syncgen.simulate(spec))
    texts = []
    for fig in figs.values():
        for ax in fig.axes:
            texts.append(ax.get_ylabel())
            if ax.get_legend():
                texts += [t.get_text() for t in ax.get_legend().get_texts()]
    joined = "\n".join(texts)
    assert "rad" not in joined and "N m" not in joined, joined
    assert "x [m]" in joined and "skew [m]" in joined and "left [N]" in joined and "force F [N]" in joined


# -- 7. a quiet run prints no figures; `pytest --figures` does --------------------------------------

def test_figures_are_printed_only_with_the_figures_flag(tmp_path):
    shutil.copy(ROOT / "tests" / "conftest.py", tmp_path / "conftest.py")
    (tmp_path / "test_one.py").write_text("def test_measures(figure):\n    figure('fuzz: 12345 inputs')\n")
    quiet = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tmp_path)],
                           capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert quiet.returncode == 0, quiet.stdout
    assert "12345" not in quiet.stdout and "measured figures" not in quiet.stdout
    loud = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--figures", str(tmp_path)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert loud.returncode == 0 and "measured figures" in loud.stdout and "fuzz: 12345 inputs" in loud.stdout
