"""An independent corpus of invalid specs (tests/bad_specs_independent/*.yaml) run through the CLI.

Each file's first line is `# path: <yaml path> @ <line>`: the YAML path the error must name (`-` for
a problem of the whole file) and the line of the offending key as an editor or `grep -n` counts
lines (`-`: the message must carry no line). For every file, `syncgen build FILE -o OUTDIR` must

  1. exit with status 2,
  2. print exactly one line on stderr, `syncgen: error: <file>[:<line>]: <yaml path>: <text>`, naming
     that path (and that line), with no traceback anywhere,
  3. write nothing: OUTDIR absent or empty, and nothing else in the scratch folder around it.

A handful also go through `syncgen verify --json`: one JSON object with "error", "path" (and "line"),
exit status 2.

Cases that reveal a defect are kept as they are and marked xfail(strict=True) in KNOWN_DEFECTS, so
the suite turns red the day the defect is fixed (and the mark has to go).
All subprocesses run in parallel from one module fixture, so the file takes a few seconds per core.
"""

from __future__ import annotations

import codecs
import concurrent.futures as cf
import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

CORPUS = Path(__file__).resolve().parent / "bad_specs_independent"
FILES = sorted(CORPUS.glob("*.yaml"))
HEADER = re.compile(r"^# path: (?P<path>\S+) @ (?P<line>\d+|-)\s*$")
PWNED = Path("/tmp/syncgen_qa_pwned")      # what the injection cases would create if anything ran them
TIMEOUT = 120

# Defects found by this corpus: the case stays as it is, the mark says what is wrong.
KNOWN_DEFECTS: dict[str, str] = {}
# Fixed since this corpus found them (the cases now pass as they were written): a NaN Jacobian on the
# domain (traceback), a numpy warning on stderr, float domain bounds beyond FLT_MAX, tangent and
# non-differentiable singularities the grid stepped over, initial_position outside the domain, the
# path of a missing domain entry, the line of an unclosed flow collection, and lines counted with
# U+2028 as a line break.

# Cases also run through `syncgen verify --json`.
VERIFY_JSON = [
    "axis_inertia_zero",
    "enc_utf16",
    "matrix_nearly_singular_float",
    "name_missing",
    "omega_singular_scalar_alpha",
    "task_domain_crosses_elbow_singularity",
    "task_h_eval_injection",
    "task_h_nan_jacobian_on_domain",
    "yaml_duplicate_key_nested",
    "yaml_two_documents",
]


@dataclass(frozen=True)
class Expected:
    path: str            # "-": a whole-file problem
    line: int | None     # None: no line in the message


def expected(file: Path) -> Expected:
    raw = file.read_bytes()
    if raw.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        text = raw.decode("utf-16")
    else:
        text = raw.decode("utf-8", errors="replace").lstrip("\ufeff")
    first = text.split("\n", 1)[0].rstrip("\r")
    m = HEADER.match(first)
    assert m, f"{file.name}: first line must be '# path: <yaml path> @ <line|->', got {first!r}"
    return Expected(m["path"], None if m["line"] == "-" else int(m["line"]))


@dataclass
class Run:
    returncode: int
    stdout: str
    stderr: str
    out_dir: Path
    scratch: Path
    pwned: bool


def _run(command: str, file: Path, scratch: Path, pwned_before: bool) -> Run:
    """Run one CLI command on file inside its own scratch folder scratch/a/b (the cwd)."""
    cwd = scratch / "a" / "b"
    cwd.mkdir(parents=True)
    out_dir = cwd / "out"
    argv = [sys.executable, "-m", "syncgen.cli", command, str(file)]
    argv += ["-o", str(out_dir)] if command == "build" else ["--json"]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}   # a user's default warning filters
    p = subprocess.run(argv, cwd=cwd, capture_output=True, timeout=TIMEOUT, env=env)
    return Run(p.returncode, p.stdout.decode("utf-8", "replace"), p.stderr.decode("utf-8", "replace"),
               out_dir, scratch, PWNED.exists() and not pwned_before)


def _selected(session) -> set[tuple[str, str]]:
    """The (command, case) pairs of this module's tests that pytest will run (after -k, --deselect)."""
    wanted = set()
    for item in session.items:
        module = getattr(item, "module", None)
        if module is not None and module.__name__ == __name__ and hasattr(item, "callspec"):
            wanted.add((item.callspec.params["command"], item.callspec.params["case"]))
    return wanted


@pytest.fixture(scope="module")
def runs(request, tmp_path_factory):
    """Every selected (command, case) run once, in parallel."""
    jobs = _selected(request.session)
    root = tmp_path_factory.mktemp("bad_specs_independent")
    pwned_before = PWNED.exists()
    workers = max(2, 2 * (os.cpu_count() or 1))
    with cf.ThreadPoolExecutor(workers) as pool:
        futures = {(cmd, case): pool.submit(_run, cmd, CORPUS / f"{case}.yaml", root / cmd / case, pwned_before)
                   for cmd, case in jobs}
        return {key: f.result() for key, f in futures.items()}


def _param(case: str, command: str):
    marks = [pytest.mark.xfail(strict=True, reason=KNOWN_DEFECTS[case])] if case in KNOWN_DEFECTS else []
    return pytest.param(command, case, id=case, marks=marks)


def _message_parts(line: str, file: Path) -> tuple[int | None, str]:
    """(line number or None, the rest after 'file[:line]: ') of a 'syncgen: error:' line."""
    prefix = f"syncgen: error: {file}"
    assert line.startswith(prefix), f"the message must start with {prefix!r}: {line!r}"
    rest = line[len(prefix):]
    m = re.match(r"^(?::(\d+))?: (.*)$", rest)
    assert m, f"expected '<file>[:<line>]: <path>: <text>' after the file name: {line!r}"
    return (int(m[1]) if m[1] else None), m[2]


def _names_path(reported: str, want: str) -> bool:
    """The reported path is the expected one or lies inside it (axes[0] covers axes[0].name)."""
    return reported == want or reported.startswith((want + ".", want + "["))


def test_corpus_is_big_and_well_formed():
    assert len(FILES) >= 45
    for file in FILES:
        expected(file)                     # every header parses
    assert set(VERIFY_JSON) <= {f.stem for f in FILES}
    assert set(KNOWN_DEFECTS) <= {f.stem for f in FILES}


@pytest.mark.parametrize("command,case", [_param(f.stem, "build") for f in FILES])
def test_build_refuses(runs, command, case):
    file = CORPUS / f"{case}.yaml"
    want = expected(file)
    r = runs[(command, case)]
    assert "Traceback" not in r.stderr and "Traceback" not in r.stdout, r.stderr[-3000:]
    assert r.returncode == 2, f"exit status {r.returncode}, stdout: {r.stdout[-500:]!r} stderr: {r.stderr[-1500:]!r}"
    lines = r.stderr.rstrip("\n").split("\n")
    assert len(lines) == 1, f"expected exactly one line on stderr, got {len(lines)}: {r.stderr!r}"
    line_no, rest = _message_parts(lines[0], file)
    if want.path != "-":
        reported = rest.split(": ", 1)[0]
        assert _names_path(reported, want.path), f"expected the path {want.path!r}: {lines[0]!r}"
        assert ": " in rest and rest.split(": ", 1)[1].strip(), f"no text after the path: {lines[0]!r}"
    if want.line is None:
        assert line_no is None, f"expected no line number: {lines[0]!r}"
    else:
        assert line_no == want.line, f"expected line {want.line}: {lines[0]!r}"
    assert not r.out_dir.exists() or not any(r.out_dir.iterdir()), f"wrote {sorted(r.out_dir.rglob('*'))}"
    left = sorted(p.relative_to(r.scratch).as_posix() for p in r.scratch.rglob("*"))
    assert left in (["a", "a/b"], ["a", "a/b", "a/b/out"]), f"files written around the output folder: {left}"
    assert not r.pwned, f"{PWNED} was created"


@pytest.mark.parametrize("command,case", [_param(c, "verify") for c in VERIFY_JSON])
def test_verify_json_refuses(runs, command, case):
    file = CORPUS / f"{case}.yaml"
    want = expected(file)
    r = runs[(command, case)]
    assert "Traceback" not in r.stderr and "Traceback" not in r.stdout, r.stderr[-3000:]
    assert r.returncode == 2, f"exit status {r.returncode}: {r.stdout[-500:]!r} {r.stderr[-500:]!r}"
    docs = r.stdout.strip().split("\n")
    assert len(docs) == 1, f"expected one JSON object on stdout: {r.stdout!r}"
    obj = json.loads(docs[0])
    assert isinstance(obj, dict) and {"error", "path"} <= obj.keys(), obj
    assert isinstance(obj["error"], str) and obj["error"], obj
    assert obj.get("exit_code") == 2, obj
    if want.path != "-":
        assert _names_path(obj["path"], want.path), obj
    assert obj.get("line") == want.line, obj
    assert "syncgen: error" not in r.stderr, f"--json must not print the text error as well: {r.stderr!r}"
    assert not r.pwned, f"{PWNED} was created"
