"""The sweep's runs on an existing Dask distributed cluster (`verify --sweep N --scheduler ADDRESS`).

ADDRESS is a scheduler address (`tcp://host:8786`, `host:8786`) or the path of a scheduler file
(`dask scheduler --scheduler-file FILE`). Connecting, and finding at least one worker, must succeed
within CONNECT_TIMEOUT seconds, else EnvironmentProblem (exit 3), never a hang.

What reaches the workers: the Spec (a frozen dataclass, pickled) and, for plant runs, the compiled
validation simulation's bytes (`client.scatter(..., broadcast=True)`: sent once to every worker),
which each worker process writes once into its own temporary folder and runs. Workers need no
shared file system with the client, but must run the same syncgen (and numpy, casadi) in Python,
on the same architecture and a compatible libc as the client (the binary is the client's). Runs
with gains (design points, sweepgain.py) are designed and compiled on the worker: those workers
need a C compiler too (`cc`, or $CC).

Batching: the runs go in batches of `batch_size(runs, threads)`, TASKS_PER_THREAD tasks per worker
thread: few enough that Dask's per-task cost (2 ms per bare task measured on the 2-core dev machine,
against 135 ms per run of the paper's rig: 0.06% of a 25-run batch; benchmarks/sweep_dask.py prints
it) stays far under 5% of a batch, enough tasks to spread the runs evenly over the workers and to
move the progress bar (it advances a batch at a time). The engine's whole overhead on a 200-run
sweep (connection, shipping, scheduling, the last batch's wait) measured 2.7% there.
"""

from __future__ import annotations

import atexit
import hashlib
import logging
import math
import os
import re
import shutil
import tempfile
import threading
from pathlib import Path

from ..errors import EnvironmentProblem
from ..spec.model import Spec

CONNECT_TIMEOUT = 10.0        # s: to reach the scheduler and to see a worker
TASKS_PER_THREAD = 16        # small batches: the last ones finish together (a task costs ~2.5 ms)
RUN_TIMEOUT = 3600.0          # s per run (as run_sim's own bound): the sweep's bound is this per batch
ADDRESS = re.compile(r"^[A-Za-z0-9_.\-\[\]]+:\d+$")   # host:port without a scheme

_lock = threading.Lock()
_exes: dict[str, Path] = {}   # on a worker: the simulations it has written, by sha256 of their bytes


def batch_size(runs: int, threads: int) -> int:
    """Runs per task: TASKS_PER_THREAD tasks per worker thread (at least one run each)."""
    return max(1, math.ceil(runs / (TASKS_PER_THREAD * max(1, threads))))


def connect(scheduler: str, timeout: float | None = None):
    """A distributed.Client on `scheduler` (address or scheduler file) with at least one worker."""
    from distributed import Client

    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    logging.getLogger("distributed").setLevel(logging.CRITICAL)   # its retries are not the user's news
    is_address = "://" in scheduler or ADDRESS.match(scheduler)
    if not is_address and not Path(scheduler).is_file():
        raise EnvironmentProblem(f"cannot reach the Dask scheduler: {scheduler!r} is neither an address "
                                 "(tcp://host:port) nor a scheduler file")
    try:
        client = (Client(scheduler, timeout=timeout) if is_address
                  else Client(scheduler_file=scheduler, timeout=timeout))
    except (OSError, TimeoutError, ValueError, KeyError) as exc:
        raise EnvironmentProblem(f"cannot reach the Dask scheduler {scheduler}: {type(exc).__name__}: "
                                 f"{str(exc)[:300]} (timeout {timeout:g} s)") from None
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (TimeoutError, OSError) as exc:
        client.close()
        raise EnvironmentProblem(f"the Dask scheduler {scheduler} has no workers (waited {timeout:g} s)") from exc
    return client


def run(spec: Spec, items: list, exe: Path | None, scheduler: str, progress=None,
        timeout: float | None = None) -> tuple[list, int, int, str]:
    """`sweep.evaluate` of `items` on the cluster: (results, batch, threads, backend description)."""
    from distributed import as_completed

    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    client = connect(scheduler, timeout)
    try:
        nthreads = client.nthreads()
        threads = sum(nthreads.values())
        batch = batch_size(len(items), threads)
        blob = client.scatter(exe.read_bytes(), broadcast=True) if exe is not None else None
        spec_f = client.scatter(spec, broadcast=True)
        chunks = [items[k:k + batch] for k in range(0, len(items), batch)]
        futures = [client.submit(run_batch, spec_f, blob, chunk, pure=False) for chunk in chunks]
        results = []
        for fut in as_completed(futures, timeout=RUN_TIMEOUT * batch):
            out = fut.result()
            results += out
            if progress:
                progress(len(out))
        return results, batch, threads, f"dask {scheduler} (workers: {len(nthreads)}, threads: {threads})"
    finally:
        client.close(timeout=timeout)


def _exe(blob: bytes) -> Path:
    """On a worker: the simulation `blob` as an executable file of this process (written once)."""
    key = hashlib.sha256(blob).hexdigest()
    with _lock:
        if key not in _exes or not _exes[key].is_file():
            folder = Path(tempfile.mkdtemp(prefix=f"syncgen-worker-{os.getpid()}-"))
            atexit.register(shutil.rmtree, folder, True)
            path = folder / f"sim-{key[:16]}"
            path.write_bytes(blob)
            path.chmod(0o700)
            _exes[key] = path
        return _exes[key]


def run_batch(spec: Spec, blob: bytes | None, items: list) -> list:
    """The task a worker runs: one batch of runs, [(index, score, figures, seconds)]."""
    from .sweep import evaluate

    exe = _exe(blob) if blob is not None else None
    return evaluate(spec, items, exe)
