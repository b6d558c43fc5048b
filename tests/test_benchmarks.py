"""The benchmark still runs and its implementations still agree with the design (no timing asserted:
the figures are the benchmark's to print, benchmarks/README.md)."""

import json
import subprocess
import sys

from conftest import ROOT


def test_benchmark_runs_and_every_implementation_agrees_with_the_design(tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "run.py"), "--n", "2", "4", "--reals", "double",
                           "float", "--reps", "2", "--ms", "1", "--no-callgrind", "--numpy-steps", "300",
                           "--quick", "--json", str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    results = json.loads(out.read_text())
    configs = results["configs"]
    assert len(configs) == 2 * 2 * 2                         # n x modes x reals
    for c in configs:
        assert c["error"] is None and c["check"]["passed"], c
        assert set(c["ns_per_step_median"]) == {"sg", "sglaw", "cas", "casd", "dense"}
    assert results["simulation"]["trajectory_ok"], results["simulation"]
    # each variant was built from the generated _sim.c (its replacements matched) and ran the same
    # number of steps to a finite state: the benchmark fails otherwise
    variants = results["simulation"]["variants"]
    assert [v["variant"] for v in variants] == ["no CSV rows", "no CSV rows, no tanh",
                                                "controller alone (Euler plant, no CSV rows)"]
