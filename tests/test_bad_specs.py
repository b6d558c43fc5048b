"""Every invalid spec is refused by the CLI: exit 2, one clear message naming file, line and path,
no traceback, nothing written.

`tests/bad_specs/*.yaml` holds one small variation of a valid 4-axis spec (BASE below) per
validation error of spec.py, yamlload.py and design.py. Each file opens with one or more
`# expect: <substring>` lines that its message must contain; the line the message must name is
marked `# <- error`, and a file without the marker is a whole-file problem (the message names
no line). The cases that are not sensible as files (too big, binary, empty) are made here.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

from syncgen.errors import SpecError

HERE = Path(__file__).parent
CASES = sorted((HERE / "bad_specs").glob("*.yaml"))
MARKER = "# <- error"

# The spec every case varies. It is valid: test_base_spec_builds proves it.
BASE = """\
syncgen: 1
name: rig4
sample_time: 1.0e-4
axes:
  - {name: q1, inertia: 1.0e-3}
  - {name: q2, inertia: 1.0e-3}
  - {name: q3, inertia: 1.0e-3}
  - {name: q4, inertia: 1.0e-3}
disturbance_observer: {gain: 2500}
coupling: {mode: coupled_error, matrix: hadamard, alpha: 0.8}
control:
  C: [250, 100, 250, 330]
  law: {type: linear, K: 6.5}
  observer_gain: 2500
simulation:
  duration: 1
  reference: {type: constant, value: [1, 2, 3, 4]}
acceptance: {settling_time_max: 1.5}
"""


@dataclass(frozen=True)
class Result:
    returncode: int
    stdout: str
    stderr: str
    written: list[str]       # whatever appeared in the output folder
    seconds: float


def run_cli(*args: str, out: Path | None = None, timeout: float = 60) -> Result:
    """`python -m syncgen.cli ARGS [-o OUT]` in a subprocess."""
    cmd = [sys.executable, "-m", "syncgen.cli", *args] + (["-o", str(out)] if out is not None else [])
    start = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    written = sorted(str(p.relative_to(out)) for p in out.rglob("*")) if out is not None and out.exists() else []
    return Result(proc.returncode, proc.stdout, proc.stderr, written, time.monotonic() - start)


def expectations(case: Path) -> tuple[list[str], int | None]:
    """The `# expect:` substrings of a case and the line its message must name (None: no line)."""
    text = case.read_text(encoding="utf-8")
    expects = re.findall(r"^# expect: (.+)$", text, re.M)
    marked = [i for i, line in enumerate(text.splitlines(), 1) if line.rstrip().endswith(MARKER)]
    assert len(marked) <= 1, f"{case.name}: more than one '{MARKER}' line"
    return expects, (marked[0] if marked else None)


@pytest.fixture(scope="module")
def built(request, tmp_path_factory) -> dict[str, Result]:
    """`syncgen build CASE -o DIR` of every selected case, one subprocess each, run side by side."""
    root = tmp_path_factory.mktemp("bad_spec_builds")
    selected = [item.callspec.params["case"] for item in request.session.items
                if hasattr(item, "callspec") and "case" in item.callspec.params
                and item.module is request.module]         # this file's cases only

    def one(case: Path) -> tuple[str, Result]:
        return case.name, run_cli("build", str(case), out=root / case.stem)

    with ThreadPoolExecutor(max_workers=min(8, os.cpu_count() or 1)) as pool:
        return dict(pool.map(one, selected))


def assert_refused(result: Result, source: str, expects: list[str], line: int | None) -> None:
    err = result.stderr
    assert result.returncode == 2, f"exit {result.returncode}, stderr:\n{err}"
    assert "Traceback" not in err, err
    assert result.written == [], f"wrote {result.written}"
    assert err.endswith("\n") and err.count("\n") == 1, f"not one line:\n{err}"
    # `syncgen: error: <file>:<line>: <path>: <text>`, without `:<line>` for whole-file problems
    where = f"syncgen: error: {source}:{line}: " if line else f"syncgen: error: {source}: "
    assert err.startswith(where), f"expected {where!r}..., got:\n{err}"
    if line is None:
        assert not re.match(r"\d+: ", err[len(where):]), f"names a line for a whole-file problem:\n{err}"
    for text in expects:
        assert text in err, f"{text!r} not in:\n{err}"


def test_corpus_is_complete():
    assert len(CASES) >= 45
    for case in CASES:
        expects, _ = expectations(case)
        assert expects, f"{case.name}: no '# expect:' line"


def test_base_spec_builds(tmp_path):
    """The spec the cases vary is valid: each case's error comes from its own change."""
    spec = tmp_path / "rig4.yaml"
    spec.write_text(BASE)
    result = run_cli("build", str(spec), out=tmp_path / "out")
    assert result.returncode == 0, result.stderr
    assert "rig4/manifest.json" in result.written


@pytest.mark.parametrize("real, error, ok", [
    ("double", 2.0 ** -45, True),     # 2% of 2^-45 is 2^-50.6, wider than a double's spacing at 2 (2^-51)
    ("double", 2.0 ** -46, False),    # 2^-51.6: finer
    ("float", 2.0 ** -16, True),      # 2% of 2^-16 is 2^-21.6, wider than a float's spacing at 2 (2^-22)
    ("float", 2.0 ** -17, False),     # 2^-22.6: finer
    ("float", 1e-9, False),           # rounds to the same float: no error the controller sees at all
])
def test_settling_band_must_be_wider_than_the_real_types_resolution(real, error, ok):
    """The refusal of acceptance_settling_below_float_resolution.yaml is the resolution of the real type
    at the reference (here 2 rad), not the size of the error: its boundary, in both real types."""
    from syncgen.spec import loads
    text = BASE.replace("value: [1, 2, 3, 4]}", f"value: [1, {2 + error!r}, 3, 4]}}\n  initial_position: [0, 2, 0, 0]")
    text = text.replace("sample_time:", f"real: {real}\nsample_time:")
    if ok:
        assert loads(text).simulation.reference.value[1] == 2 + error
    else:
        with pytest.raises(SpecError, match="finer than the spacing of"):
            loads(text)


@pytest.mark.parametrize("case", CASES, ids=[c.stem for c in CASES])
def test_bad_spec_is_refused(case: Path, built: dict[str, Result]):
    expects, line = expectations(case)
    assert_refused(built[case.name], str(case), expects, line)


@pytest.mark.parametrize("name", ["yaml_duplicate_key", "axis_typo_inertai", "omega_singular", "yaml_empty",
                                  "matrix_ill_conditioned"])
def test_verify_json_error(name: str):
    case = HERE / "bad_specs" / f"{name}.yaml"
    expects, line = expectations(case)
    result = run_cli("verify", "--json", str(case))
    assert result.returncode == 2, result.stdout + result.stderr
    assert "Traceback" not in result.stderr
    report = json.loads(result.stdout)           # the whole output is one JSON object
    assert isinstance(report, dict) and {"error", "path"} <= set(report)
    assert report["line"] == line and report["file"] == str(case)
    message = (f"{report['path']}: " if report["path"] else "") + report["error"]
    for text in expects:
        assert text in message


# --- made here: files that make no sense to keep in the repository ---------------------------------

def _flow_axes(count: int) -> bytes:
    return ("syncgen: 1\nname: big\nsample_time: 1.0e-4\naxes: [" + "{}," * (count - 1) + "{}]\n").encode()


GENERATED = {
    # id: (bytes, expected substring, the line it names or None)
    "two_megabytes": (b"syncgen: 1\n" + b"# padding padding padding padding\n" * 62000, "a spec may be at most 1048576",
                      None),
    "million_axes": (_flow_axes(1_000_000), "a spec may be at most 1048576", None),
    "axes_just_under_the_size_limit": (_flow_axes(349_000), "axes: must hold 1 to 256 axes, got 349000", 4),
    "binary": (b"\x7fELF\x02\x01\x01\x00\x00\x00" + bytes(range(256)) * 4, "file is binary", None),
    "not_utf8": ("syncgen: 1\nname: rig4\ndescription: caf\u00e9 r\u00e9glage\n".encode("latin-1"),
                 "file is not UTF-8 text", None),
    "utf16": (BASE.encode("utf-16"), "file is binary", None),
    "zero_bytes": (b"", "the file holds no YAML document", None),
}


@pytest.mark.parametrize("name", list(GENERATED))
def test_generated_bad_file_is_refused_quickly(name: str, tmp_path):
    data, expect, line = GENERATED[name]
    spec = tmp_path / f"{name}.yaml"
    spec.write_bytes(data)
    result = run_cli("build", str(spec), out=tmp_path / "out")
    assert_refused(result, str(spec), [expect], line)
    assert result.seconds < 10, f"took {result.seconds:.1f} s"


def test_missing_file_is_refused(tmp_path):
    spec = tmp_path / "absent.yaml"
    result = run_cli("build", str(spec), out=tmp_path / "out")
    assert_refused(result, str(spec), ["cannot read the spec"], None)


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
def test_endless_file_is_refused_quickly(tmp_path):
    # a device is refused before it is read (see test_spec_hostile.py for FIFOs and folders)
    result = run_cli("build", "/dev/zero", out=tmp_path / "out", timeout=30)
    assert_refused(result, "/dev/zero", ["it is a character device, not a regular file"], None)
    assert result.seconds < 10
