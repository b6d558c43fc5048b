"""`verify --sweep N --scheduler ADDRESS`: the sweep's runs on a Dask cluster (a real scheduler and two
worker processes on 127.0.0.1, started here) give the local run's results bit for bit, by address and by
scheduler file; an unreachable scheduler, or one without workers, is an exit-3 error within a timeout."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from distributed import LocalCluster

import syncgen
from syncgen.check import sweep as sweep_mod, sweepdask
from syncgen.check.simulate import compile_sim
from syncgen.errors import EnvironmentProblem
from syncgen.spec.loader import load, loads

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "specs" / "paper4_coupled_error.yaml"
GAINS = "sweep:\n  gains:\n    control.law.K: [0.5, 2]\n    control.C: [0.5, 2]\n"
# the third plant seed 1 draws for paper4_coupled_error, as the sweep drew it before gain ranges existed
SEED1_THIRD_PLANT_INERTIA = [1.1150587126729987, 0.8820682134160562, 1.2879170647219862, 1.0566471170650564]


@pytest.fixture(scope="module")
def cluster():
    with LocalCluster(processes=True, n_workers=2, threads_per_worker=1, host="127.0.0.1",
                      dashboard_address=None) as c:
        yield c


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    d = syncgen.design(load(SPEC))
    return d, compile_sim(d, tmp_path_factory.mktemp("sim"))


def _same(a: sweep_mod.SweepResult, b: sweep_mod.SweepResult) -> None:
    assert a.scores == b.scores and a.figures == b.figures      # bit for bit: floats compared with ==
    assert (a.passed, a.worst_score, a.worst_plant, a.worst_figures, a.worst_gains) == \
           (b.passed, b.worst_score, b.worst_plant, b.worst_figures, b.worst_gains)


def test_dask_gives_the_local_results_for_a_seed(cluster, compiled):
    d, exe = compiled
    local = sweep_mod.sweep(d, exe, 12, seed=3)
    steps = []
    remote = sweep_mod.sweep(d, exe, 12, seed=3, scheduler=cluster.scheduler_address, progress=steps.append)
    _same(local, remote)
    assert sum(steps) == 12 and len(steps) == 12 // remote.batch          # the bar moves a batch at a time
    assert remote.backend.startswith("dask tcp://127.0.0.1") and "workers: 2" in remote.backend
    assert remote.batch == sweepdask.batch_size(12, 2) == 1 and remote.threads == 2
    assert local.backend.startswith("local") and local.batch == 1
    assert remote.busy > 0 and len({f['steady_state_error'] for f in local.figures}) > 6
    other = sweep_mod.sweep(d, exe, 12, seed=4, scheduler=cluster.scheduler_address)
    assert other.figures != remote.figures


def test_a_seed_keeps_the_plants_it_drew_before_gain_ranges(compiled):
    d, _ = compiled
    plants, gains = sweep_mod.plan(d, 3, 1)
    assert plants[2]["inertia_scale"] == SEED1_THIRD_PLANT_INERTIA and gains == [{}, {}, {}]
    with_gains = syncgen.design(loads(SPEC.read_text() + GAINS))
    assert sweep_mod.plan(with_gains, 3, 1)[0] == plants          # gains come from a stream of their own


def test_scheduler_file_form(cluster, compiled, tmp_path):
    d, exe = compiled
    path = tmp_path / "scheduler.json"
    identity = cluster.scheduler.identity()      # what `dask scheduler --scheduler-file` writes
    path.write_text(json.dumps({k: identity[k] for k in ("type", "id", "address")}))
    _same(sweep_mod.sweep(d, exe, 4, seed=5), sweep_mod.sweep(d, exe, 4, seed=5, scheduler=str(path)))


def test_design_points_compiled_on_the_workers_match_local(cluster):
    d = syncgen.design(loads(SPEC.read_text().replace("duration: 5", "duration: 2") + GAINS))
    local = sweep_mod.sweep(d, None, 4, seed=2)
    remote = sweep_mod.sweep(d, None, 4, seed=2, scheduler=cluster.scheduler_address)
    _same(local, remote)
    assert all(set(g) == {"control.law.K", "control.C"} for g in remote.gains)


def test_batch_size_keeps_sixteen_tasks_per_worker_thread():
    assert sweepdask.batch_size(200, 2) == 7 and sweepdask.batch_size(3, 8) == 1
    assert sweepdask.batch_size(1000, 2) == 32 and sweepdask.batch_size(0, 2) == 1


@pytest.mark.parametrize("address, words", [
    ("tcp://127.0.0.1:1", "cannot reach the Dask scheduler tcp://127.0.0.1:1"),
    ("127.0.0.1:1", "cannot reach the Dask scheduler 127.0.0.1:1"),
    ("no/such/scheduler.json", "is neither an address (tcp://host:port) nor a scheduler file"),
])
def test_unreachable_scheduler_is_an_environment_problem(compiled, monkeypatch, address, words):
    monkeypatch.setattr(sweepdask, "CONNECT_TIMEOUT", 2.0)
    d, exe = compiled
    with pytest.raises(EnvironmentProblem) as info:
        sweep_mod.sweep(d, exe, 2, scheduler=address)
    assert info.value.exit_code == 3 and words in str(info.value)


def test_scheduler_without_workers_is_an_environment_problem(compiled, monkeypatch):
    monkeypatch.setattr(sweepdask, "CONNECT_TIMEOUT", 2.0)
    d, exe = compiled
    with LocalCluster(processes=True, n_workers=0, host="127.0.0.1", dashboard_address=None) as empty:
        with pytest.raises(EnvironmentProblem, match="has no workers"):
            sweep_mod.sweep(d, exe, 2, scheduler=empty.scheduler_address)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "syncgen.cli", "verify", str(SPEC), *args],
                          capture_output=True, text=True, timeout=300)


def test_cli_bad_address_exits_3_with_one_message():
    r = _cli("--sweep", "2", "--scheduler", "tcp://127.0.0.1:1")
    assert r.returncode == 3, r.stdout + r.stderr
    assert "syncgen: error: cannot reach the Dask scheduler tcp://127.0.0.1:1" in r.stderr
    assert "Traceback" not in r.stderr


def test_cli_sweep_on_the_cluster(cluster):
    r = _cli("--sweep", "4", "--json", "--scheduler", cluster.scheduler_address)
    assert r.returncode == 0, r.stdout + r.stderr
    check = next(c for c in json.loads(r.stdout)["checks"] if c["name"] == "robustness.pass_rate")
    assert check["value"] == 1.0 and "4 of 4 runs" in check["detail"]
