"""The Monte Carlo sweep on a Dask cluster against the local thread pool, on the same cores.

    .venv/bin/python benchmarks/sweep_dask.py [--runs 200] [--spec specs/paper4_coupled_error.yaml]

Starts a Dask scheduler and two worker processes (one thread each) on 127.0.0.1, runs the same
sweep (same seed) there and on the local backend (the thread pool `verify --sweep` uses without
--scheduler), checks the results are identical, and prints: the wall times and their ratio (target:
Dask within 1.2x of local), the engine's overhead per run and as a share of the sweep (wall time
not spent in runs on a busy thread; target under 5%), the batch size, Dask's bare per-task cost
(no-op tasks), and the start-up of a local cluster (what a `LocalCluster` backend would add to
every `verify --sweep` on one machine).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def _noop(x):
    return x


def task_cost(client, n: int = 400) -> float:
    """s per task of Dask itself: submit n no-op tasks and gather them."""
    client.gather(client.map(_noop, range(n), pure=False))     # warm-up
    t0 = time.perf_counter()
    client.gather(client.map(_noop, range(n), pure=False))
    return (time.perf_counter() - t0) / n


def line(name: str, r) -> str:
    return (f"{name:<34} wall {r.elapsed:7.2f} s  busy {r.busy:7.2f} s over {r.threads} threads  "
            f"overhead {r.overhead:6.3f} s = {1e3 * r.overhead / r.runs:6.2f} ms/run = "
            f"{100 * r.overhead / r.elapsed:5.2f}% of the sweep  batch {r.batch}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--spec", default=str(ROOT / "specs" / "paper4_coupled_error.yaml"))
    args = ap.parse_args()

    from distributed import Client, LocalCluster

    import syncgen
    from syncgen.check import sweep as sweep_mod
    from syncgen.check import sweepdask
    from syncgen.check.simulate import compile_sim
    from syncgen.spec.loader import load

    d = syncgen.design(load(args.spec))
    print(f"spec {args.spec}: {args.runs} runs, seed {args.seed}, {os.cpu_count()} cores on this machine")
    with tempfile.TemporaryDirectory() as tmp:
        exe = compile_sim(d, Path(tmp))
        sweep_mod.sweep(d, exe, 4, seed=args.seed)                   # warm caches (design, page cache)
        local = sweep_mod.sweep(d, exe, args.runs, seed=args.seed)
        t0 = time.perf_counter()
        with LocalCluster(processes=True, n_workers=2, threads_per_worker=1, host="127.0.0.1",
                          dashboard_address=None) as cluster:
            startup = time.perf_counter() - t0
            with Client(cluster.scheduler_address) as client:
                per_task = task_cost(client)
            sweep_mod.sweep(d, exe, 4, seed=args.seed, scheduler=cluster.scheduler_address)   # warm workers
            remote = sweep_mod.sweep(d, exe, args.runs, seed=args.seed, scheduler=cluster.scheduler_address)
    same = remote.scores == local.scores and remote.figures == local.figures and \
        remote.worst_plant == local.worst_plant
    print(line("local thread pool", local))
    print(line("dask, 2 worker processes x 1 thread", remote))
    print(f"dask / local wall time: {remote.elapsed / local.elapsed:.3f} (target <= 1.2)")
    print(f"engine overhead (dask): {1e3 * remote.overhead / remote.runs:.2f} ms per run, "
          f"{100 * remote.overhead / remote.elapsed:.2f}% of the sweep (target < 5%)")
    print(f"batch size: {remote.batch} runs per task = ceil({remote.runs} runs / ({sweepdask.TASKS_PER_THREAD} tasks x {remote.threads} "
          f"worker threads)); one run takes {1e3 * remote.busy / remote.runs:.1f} ms, a bare Dask task "
          f"{1e3 * per_task:.2f} ms: {100 * per_task / (remote.batch * remote.busy / remote.runs):.3f}% of a batch")
    print(f"local cluster start-up (would add to every local sweep): {startup:.2f} s")
    print(f"results identical (scores, figures, worst plant): {same}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
