"""Writing a build's folder: atomically, under a lock, replacing only what syncgen wrote.

A build is written into a fresh temporary folder beside the target and swapped in whole (Linux
renameat2 RENAME_EXCHANGE, else two renames), so a failed or killed build leaves the previous output
whole; builds into one folder take turns on a flock of it, and each cleans up after a killed one.
An existing `DIR/<name>` is replaced only if it is a syncgen build holding nothing but the files its
manifest lists and the manifest: a folder of the user's, a file, a symbolic link, an unreadable
manifest or an extra file is refused (EnvironmentProblem, exit 3) and left as it was.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from ..errors import EnvironmentProblem

MANIFEST = "manifest.json"


def stale_files(files: dict[str, bytes], target: Path) -> list[str]:
    """Names of the files that differ from, are missing from, or are extra in `target`. A location a
    build would refuse (a file, a link, a folder that is not a syncgen build or holds files of the
    user's) raises EnvironmentProblem here too, so `build --check` answers as `build` would."""
    _check_out_dir(target.parent)
    _check_target(target)
    out = []
    for fname, data in sorted(files.items()):
        path = target / fname
        if not path.is_file() or path.read_bytes() != data:
            out.append(fname)
    if target.is_dir():
        out += sorted(p.name for p in target.iterdir() if p.name not in files)
    return out


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap two directories (Linux renameat2 RENAME_EXCHANGE). False if unsupported."""
    libc_name = ctypes.util.find_library("c")
    if not libc_name:
        return False
    libc = ctypes.CDLL(libc_name, use_errno=True)
    fn = getattr(libc, "renameat2", None)
    if fn is None:
        return False
    AT_FDCWD, RENAME_EXCHANGE = -100, 2
    rc = fn(AT_FDCWD, os.fsencode(a), AT_FDCWD, os.fsencode(b), RENAME_EXCHANGE)
    return rc == 0


# fsync of a folder and flock are not supported everywhere (some file systems, NFS, non-POSIX
# systems): where they are not, a build still works, without that guarantee
_UNSUPPORTED = {errno.EINVAL, errno.EBADF, errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EACCES,
                errno.EPERM, errno.EISDIR}


def _fsync_dir(path: Path) -> None:
    """Make the folder's entries (created files, renames) durable, not only its files' contents."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError as exc:
        if exc.errno not in _UNSUPPORTED:
            raise
    finally:
        os.close(fd)


@contextlib.contextmanager
def _locked(out_dir: Path, on_wait=None) -> Iterator[bool]:
    """Hold an exclusive advisory lock on out_dir, so builds into one folder run one at a time;
    `on_wait()` is called if another build holds it. Yields whether the lock is held (False where
    the system or file system cannot lock a folder)."""
    try:
        import fcntl
        fd = os.open(out_dir, os.O_RDONLY)
    except (ImportError, OSError):
        yield False
        return
    try:
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                if on_wait is not None:
                    on_wait()
                fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError as exc:
            if exc.errno not in _UNSUPPORTED:
                raise
            yield False
            return
        yield True
    finally:
        os.close(fd)                    # releases the lock


def _recover(out_dir: Path, target: Path) -> None:
    """Under the lock: put back the previous output a killed build had moved aside (the two-rename
    fallback), then remove the temporary folders killed builds left. None belongs to a live build."""
    name = target.name
    left = [p for p in out_dir.iterdir() if p.is_dir() and not p.is_symlink()
            and p.name.startswith((f".{name}.new-", f".{name}.old-"))]
    old = [p for p in left if p.name.startswith(f".{name}.old-")]
    if old and not target.exists():
        keep = max(old, key=lambda p: p.stat().st_mtime)     # the whole previous output, renamed aside
        os.rename(keep, target)
        left.remove(keep)
    for p in left:
        shutil.rmtree(p, ignore_errors=True)


def _check_out_dir(out_dir: Path) -> None:
    """-o must be a folder, or a link to one, or not exist yet."""
    if out_dir.is_symlink() and not out_dir.exists():
        raise EnvironmentProblem(f"{out_dir} is a symbolic link to nothing; give -o a folder")
    if out_dir.exists() and not out_dir.is_dir():
        raise EnvironmentProblem(f"{out_dir} exists and is not a folder; give -o a folder (the build goes into "
                                 f"a folder inside it)")


def _foreign(target: Path) -> str | None:
    """Why `target` is not a syncgen build that may be replaced whole (None: it is one)."""
    manifest = target / MANIFEST
    try:
        if not stat.S_ISREG(manifest.lstat().st_mode):
            return f"its {MANIFEST} is not a regular file"
        listed = json.loads(manifest.read_bytes())["files"]
        if not isinstance(listed, dict) or not all(isinstance(k, str) for k in listed):
            raise TypeError
    except FileNotFoundError:
        return f"it has no {MANIFEST}, so it is not a syncgen build"
    except (OSError, ValueError, KeyError, TypeError, UnicodeDecodeError):
        return f"its {MANIFEST} cannot be read as a syncgen manifest"
    entries = sorted(os.listdir(target))
    extra = [e for e in entries if e != MANIFEST and e not in listed]
    if extra:
        return "it holds files syncgen did not write: " + ", ".join(repr(e) for e in extra[:20]) + \
            (f" and {len(extra) - 20} more" if len(extra) > 20 else "")
    odd = [e for e in entries if not stat.S_ISREG((target / e).lstat().st_mode)]
    if odd:
        return "these are not regular files: " + ", ".join(repr(e) for e in odd[:20])
    return None


def _check_target(target: Path) -> None:
    """Under the lock: refuse to replace anything but a syncgen build (or nothing)."""
    if target.is_symlink():
        raise EnvironmentProblem(f"{target} is a symbolic link; syncgen replaces a build folder whole and does "
                                 f"not follow links: remove it, or build into the folder it points to with -o")
    if not target.exists():
        return
    if not target.is_dir():
        raise EnvironmentProblem(f"{target} exists and is not a folder; not overwriting it: move it away, or "
                                 f"build with -o into another folder")
    why = _foreign(target)
    if why is not None:
        raise EnvironmentProblem(f"{target} exists and {why}; not replacing it (a build replaces the whole "
                                 f"folder): move it away, or build with -o into another folder")


def write(files: dict[str, bytes], out_dir: Path, name: str, on_wait=None) -> Path:
    """Write `files` as the folder out_dir/name, replacing any previous one atomically.

    The files go to a temporary sibling first; only when all are written and synced is it swapped
    into place, so a failure or a kill at any point leaves the previous output whole. Builds into
    one folder take turns on a lock on it (`on_wait()` is called when this one has to wait); each
    cleans up after a killed one. Only a previous syncgen build is replaced (`_check_target`)."""
    out_dir = Path(out_dir)
    target = out_dir / name
    try:
        _check_out_dir(out_dir)
        created = not out_dir.exists()
        out_dir.mkdir(parents=True, exist_ok=True)
        if created:
            _fsync_dir(out_dir.parent)
        with _locked(out_dir, on_wait) as locked:
            if locked and not target.is_symlink():
                _recover(out_dir, target)
            _check_target(target)
            _write_locked(files, out_dir, target)
            _fsync_dir(out_dir)
    except OSError as exc:
        raise EnvironmentProblem(f"cannot write the build into {out_dir}: {exc.strerror or exc}") from None
    return target


def _write_locked(files: dict[str, bytes], out_dir: Path, target: Path) -> None:
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.new-", dir=out_dir))
    try:
        for fname, data in files.items():
            with open(tmp / fname, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
        os.chmod(tmp, 0o755)
        _fsync_dir(tmp)
        if not target.exists():
            os.rename(tmp, target)
            return
        if _exchange(tmp, target):
            shutil.rmtree(tmp)          # tmp now holds the previous output
            return
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=out_dir))
        os.rmdir(old)
        os.rename(target, old)          # not atomic between these two renames: only where
        os.rename(tmp, target)          # renameat2 is missing (non-Linux)
        shutil.rmtree(old)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
