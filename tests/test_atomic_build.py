"""`syncgen build` writes its folder atomically and nowhere else (issue 5, CLI contract).

A build is killed with SIGKILL at chosen points inside emit.output.write (deterministically: a small
wrapper patches os.fsync, output._exchange, os.rename or shutil.rmtree to kill the process, then
runs the CLI); the previous output must be untouched, byte for byte, or wholly replaced by the new
one: never a mix, never a partial folder in its place. Temporary `.<name>.new-*` siblings may
remain after a SIGKILL; nothing else may. And a build writes only under its -o folder.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

SPEC = ROOT / "specs" / "gantry2.yaml"
NAME = "gantry2"

WRAPPER = r'''
"""Run the syncgen CLI, but SIGKILL the process at the point named by $SYNCGEN_TEST_KILL_AT."""
import os, signal, sys
from pathlib import Path

import syncgen.emit.output as cg

where = os.environ["SYNCGEN_TEST_KILL_AT"]


def die():
    sys.stdout.flush()
    sys.stderr.flush()
    os.kill(os.getpid(), signal.SIGKILL)


def is_tmp(path):
    name = Path(os.fsdecode(path)).name
    return name.startswith(".") and ".new-" in name


if os.environ.get("SYNCGEN_TEST_NO_EXCHANGE"):   # a system without renameat2: the two-rename fallback
    cg._exchange = lambda a, b: False

if where.startswith("fsync:"):          # fsync number k of a file: files 1..k-1 written and synced, file k written
    import stat
    k, count, real_fsync = int(where.split(":")[1]), [0], os.fsync

    def fsync(fd):
        if stat.S_ISREG(os.fstat(fd).st_mode):
            count[0] += 1
            if count[0] == k:
                die()
        return real_fsync(fd)
    cg.os.fsync = fsync
elif where == "between_renames":        # fallback: the previous output moved aside, the new one not in yet
    real_rename = os.rename

    def rename(a, b, *args, **kw):
        result = real_rename(a, b, *args, **kw)
        if ".old-" in Path(os.fsdecode(b)).name:
            die()
        return result
    cg.os.rename = rename
elif where == "before_swap":            # every file written and synced, nothing swapped in yet
    real_rename = os.rename

    def rename(a, b, *args, **kw):
        if is_tmp(a):
            die()
        return real_rename(a, b, *args, **kw)
    cg._exchange = lambda a, b: die()
    cg.os.rename = rename
elif where == "after_swap":             # the new folder in place, the old one not yet removed
    real_rmtree, real_rename = cg.shutil.rmtree, os.rename

    def rmtree(path, *args, **kw):
        if is_tmp(path):
            die()
        return real_rmtree(path, *args, **kw)

    def rename(a, b, *args, **kw):
        result = real_rename(a, b, *args, **kw)
        if is_tmp(a):
            die()
        return result
    cg.shutil.rmtree = rmtree
    cg.os.rename = rename
else:
    raise SystemExit(f"unknown kill point {where}")

from syncgen.cli import main
sys.argv = ["syncgen", *sys.argv[1:]]
main()
'''


def _env(tmp: Path) -> dict:
    tmp.mkdir(parents=True, exist_ok=True)
    return {**os.environ, "PYTHONDONTWRITEBYTECODE": "1", "TMPDIR": str(tmp)}


def syncgen_build(spec: Path, out: Path, env: dict, *extra: str, cwd: Path | None = None):
    return subprocess.run([sys.executable, "-m", "syncgen.cli", "build", str(spec), "-o", str(out), *extra],
                          capture_output=True, text=True, timeout=300, env=env, cwd=cwd)


def killed_build(wrapper: Path, where: str, spec: Path, out: Path, env: dict):
    return subprocess.run([sys.executable, str(wrapper), "build", str(spec), "-o", str(out)],
                          capture_output=True, text=True, timeout=300,
                          env={**env, "SYNCGEN_TEST_KILL_AT": where})


def contents(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def assert_complete(folder: Path) -> None:
    """Every file the manifest lists is there with its hash, and nothing else."""
    manifest = json.loads((folder / "manifest.json").read_text())
    files = contents(folder)
    assert sorted(files) == sorted([*manifest["files"], "manifest.json"])
    for fname, digest in manifest["files"].items():
        assert hashlib.sha256(files[fname]).hexdigest() == digest, fname


def strays(out: Path, allow_old: bool = False) -> list[str]:
    """Entries of `out` besides the target; only temporary `.<name>.new-*` siblings are allowed
    (and `.<name>.old-*` with allow_old)."""
    other = sorted(p.name for p in out.iterdir() if p.name != NAME)
    bad = [n for n in other if not re.fullmatch(rf"\.{NAME}\.{'(new|old)' if allow_old else 'new'}-\w+", n)]
    assert not bad, f"unexpected entries next to the build: {bad}"
    return other


@pytest.fixture(scope="module")
def specs(tmp_path_factory):
    """The original spec and a changed one (other gains, so every generated file but the sim and
    CMake differs), under the same file name, with the output each gives."""
    base = tmp_path_factory.mktemp("specs")
    old_spec, new_spec = base / "old" / f"{NAME}.yaml", base / "new" / f"{NAME}.yaml"
    old_spec.parent.mkdir()
    new_spec.parent.mkdir()
    text = SPEC.read_text()
    changed, n = re.subn(r"law: \{type: linear, K: 15\}", "law: {type: linear, K: 16}", text)
    assert n == 1, "gantry2.yaml changed: update this test's edit"
    old_spec.write_text(text)
    new_spec.write_text(changed)
    env = _env(base / "tmp")
    expected = {}
    for key, spec in (("old", old_spec), ("new", new_spec)):
        r = syncgen_build(spec, base / f"ref_{key}", env)
        assert r.returncode == 0, r.stderr
        expected[key] = contents(base / f"ref_{key}" / NAME)
    assert expected["old"][f"{NAME}.c"] != expected["new"][f"{NAME}.c"]
    wrapper = base / "kill_build.py"
    wrapper.write_text(WRAPPER)
    return {"old": old_spec, "new": new_spec, "expected": expected, "wrapper": wrapper}


KILL_POINTS = ["fsync:1", "fsync:2", "fsync:last", "before_swap", "after_swap"]


@pytest.mark.parametrize("point", KILL_POINTS)
def test_killed_rebuild_leaves_old_or_new_output_whole(specs, point, tmp_path):
    out, env = tmp_path / "out", _env(tmp_path / "tmp")
    r = syncgen_build(specs["old"], out, env)
    assert r.returncode == 0, r.stderr
    target = out / NAME
    before = contents(target)
    assert before == specs["expected"]["old"]
    inode = target.stat().st_ino
    where = f"fsync:{len(specs['expected']['new'])}" if point == "fsync:last" else point
    expect = "new" if point == "after_swap" else "old"

    r = killed_build(specs["wrapper"], where, specs["new"], out, env)
    assert r.returncode == -signal.SIGKILL, f"the kill point {where} was not reached:\n{r.stdout}{r.stderr}"
    assert target.is_dir() and not target.is_symlink()
    after = contents(target)
    assert after in (specs["expected"]["old"], specs["expected"]["new"]), "a mix of old and new files"
    assert after == specs["expected"][expect]
    if expect == "old":
        assert after == before and target.stat().st_ino == inode    # the very same folder, untouched
    assert_complete(target)
    left = strays(out)
    print(f"\n[kill at {where}] target = {expect} output, whole; left behind: {left}")

    # the next build works and puts the new output in place
    r = syncgen_build(specs["new"], out, env)
    assert r.returncode == 0, r.stderr
    assert contents(target) == specs["expected"]["new"]
    assert_complete(target)
    after_next = strays(out)
    print(f"[kill at {where}] after the next build: left behind {after_next}")
    # the next build removes what the killed one left behind, and leaves nothing of its own
    assert after_next == []


@pytest.mark.parametrize("point", ["fsync:1", "fsync:last", "before_swap", "after_swap"])
def test_killed_first_build_leaves_no_partial_folder(specs, point, tmp_path):
    out, env = tmp_path / "out", _env(tmp_path / "tmp")
    where = f"fsync:{len(specs['expected']['new'])}" if point == "fsync:last" else point
    r = killed_build(specs["wrapper"], where, specs["new"], out, env)
    assert r.returncode == -signal.SIGKILL, f"the kill point {where} was not reached:\n{r.stdout}{r.stderr}"
    target = out / NAME
    if point == "after_swap":
        assert contents(target) == specs["expected"]["new"]
    else:
        assert not target.exists(), f"a partial {NAME}/ after a kill at {where}: {sorted(os.listdir(target))}"
    strays(out)
    r = syncgen_build(specs["new"], out, env)
    assert r.returncode == 0, r.stderr
    assert contents(target) == specs["expected"]["new"]


def test_kill_between_the_fallback_renames_loses_nothing(specs, tmp_path):
    """Where RENAME_EXCHANGE is missing, a kill between the two renames leaves the previous output
    only as `.<name>.old-*`. The next build puts it back before anything else, so that build, killed
    too, still leaves the previous output whole; the build after that succeeds."""
    out, env = tmp_path / "out", _env(tmp_path / "tmp")
    fallback = {**env, "SYNCGEN_TEST_NO_EXCHANGE": "1"}
    assert syncgen_build(specs["old"], out, env).returncode == 0
    r = killed_build(specs["wrapper"], "between_renames", specs["new"], out, fallback)
    assert r.returncode == -signal.SIGKILL, r.stdout + r.stderr
    assert not (out / NAME).exists()
    assert any(n.startswith(f".{NAME}.old-") for n in strays(out, allow_old=True))
    r = killed_build(specs["wrapper"], "fsync:1", specs["new"], out, fallback)
    assert r.returncode == -signal.SIGKILL, r.stdout + r.stderr
    assert contents(out / NAME) == specs["expected"]["old"]
    r = syncgen_build(specs["new"], out, env)
    assert r.returncode == 0, r.stderr
    assert contents(out / NAME) == specs["expected"]["new"]
    assert strays(out) == []


def test_unwritable_out_folder_is_an_environment_problem(specs, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    r = syncgen_build(specs["new"], blocker / "out", _env(tmp_path / "tmp"))
    assert r.returncode == 3, r.stderr
    assert "cannot write the build into" in r.stderr and "Traceback" not in r.stderr


def test_concurrent_builds_into_one_folder(specs, tmp_path):
    """Builds of the old and the new spec started together into one folder all succeed (they take
    turns on the folder's lock, so none sweeps another's temporary folder), and the result is one of
    the two outputs, whole, with nothing left beside it."""
    out, env = tmp_path / "out", _env(tmp_path / "tmp")
    cmd = [sys.executable, "-m", "syncgen.cli", "build"]
    procs = [subprocess.Popen([*cmd, str(specs["old" if i % 2 else "new"]), "-o", str(out)], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for i in range(4)]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    for p in procs:
        p.stdout.close()
        p.stderr.close()
    assert all(rc == 0 for rc, _ in results), results
    assert contents(out / NAME) in (specs["expected"]["old"], specs["expected"]["new"])
    assert_complete(out / NAME)
    assert strays(out) == []


def test_a_build_waits_for_the_folder_lock_before_it_sweeps(specs, tmp_path):
    """While another build holds out/'s lock, its temporary folder is live: a second build waits,
    touches nothing, and sweeps only once the lock is free."""
    import fcntl
    out, env = tmp_path / "out", _env(tmp_path / "tmp")
    out.mkdir()
    live = out / f".{NAME}.new-live"
    live.mkdir()
    fd = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        proc = subprocess.Popen([sys.executable, "-m", "syncgen.cli", "build", str(specs["new"]), "-o", str(out)],
                                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        with pytest.raises(subprocess.TimeoutExpired):
            proc.wait(timeout=8)                  # design takes about a second; then it blocks on the lock
        assert live.is_dir() and not (out / NAME).exists()
    finally:
        os.close(fd)
    assert proc.wait(timeout=300) == 0
    assert proc.stderr.read() == f"syncgen: waiting for another build into {out} to finish\n"
    proc.stderr.close()
    assert not live.exists()
    assert contents(out / NAME) == specs["expected"]["new"]


def test_a_build_leaves_other_builds_leftovers_alone(specs, tmp_path):
    """The sweep removes only this build's own leftovers (`.<name>.new-*`), not another name's."""
    out, env = tmp_path / "out", _env(tmp_path / "tmp")
    out.mkdir()
    (out / f".{NAME}.new-dead1").mkdir()
    (out / f".{NAME}.new-dead1" / "half.c").write_text("/* a killed build */")
    (out / f".{NAME}x.new-other").mkdir()
    (out / "keep.txt").write_text("mine")
    assert syncgen_build(specs["new"], out, env).returncode == 0
    assert sorted(p.name for p in out.iterdir()) == sorted([NAME, f".{NAME}x.new-other", "keep.txt"])


def test_rebuild_replaces_every_file(specs, tmp_path):
    """Old spec, then the changed one: all files new, the folder replaced as one."""
    out, env = tmp_path / "out", _env(tmp_path / "tmp")
    assert syncgen_build(specs["old"], out, env).returncode == 0
    assert contents(out / NAME) == specs["expected"]["old"]
    assert syncgen_build(specs["new"], out, env).returncode == 0
    assert contents(out / NAME) == specs["expected"]["new"]
    assert strays(out) == []
    # an extra file a user dropped into the folder: the build refuses (exit 3) and touches nothing
    (out / NAME / "notes.txt").write_text("mine")
    r = syncgen_build(specs["old"], out, env)
    assert r.returncode == 3 and "notes.txt" in r.stderr, r.stdout + r.stderr
    assert contents(out / NAME) == {**specs["expected"]["new"], "notes.txt": b"mine"}


def test_fallback_without_renameat2_replaces_the_folder(specs, tmp_path, monkeypatch):
    """The two-rename path (where RENAME_EXCHANGE is missing) also ends with the new folder whole."""
    from syncgen.emit import output as codegen
    files_old = specs["expected"]["old"]
    files_new = specs["expected"]["new"]
    codegen.write(files_old, tmp_path, NAME)
    monkeypatch.setattr(codegen, "_exchange", lambda a, b: False)
    codegen.write(files_new, tmp_path, NAME)
    assert contents(tmp_path / NAME) == files_new
    assert sorted(p.name for p in tmp_path.iterdir()) == [NAME]


def _snapshot(root: Path) -> dict[str, tuple]:
    snap = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for d in dirnames:
            p = Path(dirpath) / d
            snap[str(p.relative_to(root))] = ("dir", p.stat().st_mode)
        for f in filenames:
            p = Path(dirpath) / f
            st = p.lstat()
            snap[str(p.relative_to(root))] = ("file", st.st_mode, st.st_size, st.st_mtime_ns,
                                              hashlib.sha256(p.read_bytes()).hexdigest())
    return snap


@pytest.fixture
def sandbox(tmp_path):
    """tmp_path holds the spec, a working directory, $TMPDIR and $HOME; -o is tmp_path/out."""
    for d in ("spec", "cwd", "tmp", "home"):
        (tmp_path / d).mkdir()
    spec = tmp_path / "spec" / SPEC.name
    shutil.copyfile(SPEC, spec)
    env = {**_env(tmp_path / "tmp"), "HOME": str(tmp_path / "home")}
    return tmp_path, spec, env


def test_build_writes_only_under_its_out_folder(sandbox):
    root, spec, env = sandbox
    out = root / "out" / "nested"          # -o need not exist yet
    before = _snapshot(root)
    r = syncgen_build(spec, out, env, cwd=root / "cwd")
    assert r.returncode == 0, r.stderr
    after = _snapshot(root)
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    outside = [k for k in changed if not (k == "out" or k.startswith("out/"))]
    print(f"\n[{NAME}] changed under tmp_path: {changed}")
    assert outside == [], f"syncgen build wrote outside -o: {outside}"
    assert sorted(os.listdir(out)) == [NAME]
    assert_complete(out / NAME)
    # --check writes nothing at all
    before = _snapshot(root)
    r = syncgen_build(spec, out, env, "--check", cwd=root / "cwd")
    assert r.returncode == 0, r.stdout + r.stderr
    assert _snapshot(root) == before


_WRITE_FLAGS = re.compile(r"O_WRONLY|O_RDWR|O_CREAT|O_TRUNC|O_APPEND")
_PATH_ARG = re.compile(r'(?:(-?\d+|AT_FDCWD)(?:<([^>]*)>)?, )?"([^"]*)"')


def _written_paths(log: str, cwd: Path) -> set[str]:
    """Paths a strace -f -y log shows created, opened for writing, renamed, removed or chmod'ed."""
    out = set()
    for line in log.splitlines():
        m = re.match(r"\d+\s+(\w+)\((.*)\)\s+=\s+(-?\d+)", line)
        if not m or m.group(3).startswith("-"):
            continue
        call, args = m.group(1), m.group(2)
        if call in ("open", "openat", "openat2") and not _WRITE_FLAGS.search(args):
            continue
        for _dirfd, dirpath, path in _PATH_ARG.findall(args):
            base = Path(dirpath) if dirpath else cwd
            out.add(os.path.normpath(path if os.path.isabs(path) else base / path))
    return out


def test_strace_log_parser():
    log = "\n".join([
        '12 openat(AT_FDCWD</w>, "/x/a.c", O_WRONLY|O_CREAT|O_TRUNC|O_CLOEXEC, 0666) = 3',
        '12 openat(AT_FDCWD</w>, "/x/read.c", O_RDONLY|O_CLOEXEC) = 3',
        '12 openat(AT_FDCWD</w>, "/x/missing", O_WRONLY|O_CREAT, 0666) = -1 ENOENT (No such file or directory)',
        '13 unlinkat(3</t/d>, "b.o", 0) = 0',
        '13 rename("/x/.n.new-1", "/x/n") = 0',
        '13 renameat2(AT_FDCWD</w>, "rel/a", AT_FDCWD</w>, "/x/b", RENAME_EXCHANGE) = 0',
        '13 mkdir("c", 0777) = 0',
    ])
    assert _written_paths(log, Path("/cwd")) == {"/x/a.c", "/t/d/b.o", "/x/.n.new-1", "/x/n", "/w/rel/a", "/x/b",
                                                 "/cwd/c"}


def test_build_writes_only_under_its_out_folder_strace(sandbox):
    """Stricter than the snapshot: no file outside -o and $TMPDIR is even opened for writing."""
    if shutil.which("strace") is None:
        pytest.fail("strace is not installed: run the README's set-up command")
    root, spec, env = sandbox
    out = root / "out"
    log = root.parent / f"{root.name}.strace"      # outside the sandbox on purpose
    cmd = ["strace", "-f", "-qq", "-y", "-o", str(log), "-e",
           "trace=open,openat,creat,mkdir,mkdirat,rename,renameat,renameat2,unlink,unlinkat,rmdir,link,"
           "linkat,symlink,symlinkat,chmod,fchmodat,truncate",
           sys.executable, "-m", "syncgen.cli", "build", str(spec), "-o", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env, cwd=root / "cwd")
    if r.returncode != 0 and "ptrace" in r.stderr:
        pytest.skip(f"strace cannot trace here: {r.stderr.strip()[:200]}")
    assert r.returncode == 0, r.stderr
    written = _written_paths(log.read_text(), root / "cwd")
    log.unlink()
    allowed = (str(out), str(root / "tmp"), "/dev/null", "/dev/tty")
    outside = sorted(p for p in written if not any(p == a or p.startswith(a + os.sep) for a in allowed))
    print(f"\n[{NAME}] {len(written)} paths written, under -o or $TMPDIR: "
          f"{sorted(os.path.relpath(p, root) for p in written)}")
    assert outside == [], f"syncgen build wrote outside -o and $TMPDIR: {outside}"
    assert any(p.startswith(str(out) + os.sep) for p in written)
    assert os.listdir(root / "tmp") == []        # and it cleans up its temporary files


def test_build_over_a_symlinked_target_folder(specs, tmp_path):
    env = _env(tmp_path / "tmp")
    real, out = tmp_path / "real", tmp_path / "out"
    assert syncgen_build(specs["old"], real, env).returncode == 0
    before = {p.name: p.read_bytes() for p in (real / NAME).iterdir()}
    out.mkdir()
    (out / NAME).symlink_to(real / NAME, target_is_directory=True)
    r = syncgen_build(specs["new"], out, env)
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    assert r.returncode == 3 and "symbolic link" in r.stderr, r.stdout + r.stderr   # refused with a message
    assert strays(out) == []
    assert (out / NAME).is_symlink()
    assert {p.name: p.read_bytes() for p in (real / NAME).iterdir()} == before    # the link's target untouched
