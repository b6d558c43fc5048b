"""Hostile environments for code emission: a spec whose file name and path carry make, CMake, C and
JSON syntax builds into files where that text is inert (the C, make and CMake files never name the
spec file; the manifest names it as a JSON string); free spec text (task coordinate units) cannot
end a C comment; and `build -o DIR` replaces only a syncgen build: a user's folder, a file or a
symbolic link at DIR/<name>, or -o a file, is refused with exit 3 and left byte for byte."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import syncgen
from syncgen.emit import codegen, output
from syncgen.emit.ctext import comment_text
from syncgen.errors import EnvironmentProblem, SpecError
from syncgen.spec.model import TaskCoordinate

from conftest import ROOT

SPEC = ROOT / "specs" / "gantry2.yaml"
NAME = "gantry2"
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wcomment", "-trigraphs", "-Wtrigraphs"]
# a folder and a file name holding what ends or escapes a C comment, a make or CMake line, a JSON string
HOSTILE_DIR = "d */ #error C_DIR_PWNED /* ??/ \\"
HOSTILE_FILE = ("g\n$(shell touch MK_PWNED)\n\texecute_process(COMMAND touch CM_PWNED)\n"
                "${x} \"; # *\\\n#error C_PWNED ??= ??)\\\n.yaml")      # no "/": it is one file name


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "syncgen.cli", *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


@pytest.fixture(scope="module")
def hostile(tmp_path_factory):
    """A copy of gantry2.yaml under a hostile path, built into out/gantry2; and a plain build."""
    root = tmp_path_factory.mktemp("hostile")
    spec = root / HOSTILE_DIR / HOSTILE_FILE
    spec.parent.mkdir(parents=True)
    shutil.copyfile(SPEC, spec)
    r = run_cli("build", str(spec), "-o", str(root / "out"), cwd=root)
    assert r.returncode == 0, r.stderr
    r = run_cli("build", str(SPEC), "-o", str(root / "plain"), cwd=root)
    assert r.returncode == 0, r.stderr
    return root, root / "out" / NAME


def test_a_file_name_that_is_not_unicode_gives_a_manifest_every_json_parser_reads(tmp_path):
    spec = Path(os.fsdecode(bytes(tmp_path) + b"/g\xff\xfe\x1b[31m\xed\xa0\x80.yaml"))
    shutil.copyfile(SPEC, spec)
    r = run_cli("build", str(spec), "-o", str(tmp_path / "out"))
    assert r.returncode == 0, r.stderr
    raw = (tmp_path / "out" / NAME / "manifest.json").read_bytes()
    assert raw.isascii()
    name = json.loads(raw)["spec"]
    name.encode("utf-8")                                  # no lone surrogate: strict parsers accept it
    assert name.startswith("g\\xff\\xfe\x1b[31m")


def _no_pwned(root: Path) -> None:
    hits = [str(p) for p in root.rglob("*PWNED*") if not p.is_dir() or p.name.startswith(("MK_", "CM_"))]
    assert not [h for h in hits if HOSTILE_DIR not in h and HOSTILE_FILE not in h], hits


def test_the_hostile_name_reaches_only_the_manifest(hostile):
    root, build = hostile
    for path in sorted(build.iterdir()):
        text = path.read_bytes()
        if path.name == "manifest.json":
            assert json.loads(text)["spec"] == HOSTILE_FILE          # a JSON string, escaped
            assert b"\n$(shell" not in text and text.isascii()
        else:
            assert b"PWNED" not in text and b"$(shell" not in text and b"execute_process" not in text, path.name
            # and the file does not depend on the spec's name or place at all
            assert text == (root / "plain" / NAME / path.name).read_bytes(), path.name


def test_the_make_fragment_runs_nothing(hostile, tmp_path):
    root, build = hostile
    (tmp_path / "main.c").write_text(f'#include "{NAME}.h"\nint main(void) {{ return {NAME.upper()}_N_AXES - 2; }}\n')
    (tmp_path / "Makefile").write_text(f"include {build}/{NAME}.mk\n"
                                       f"app: main.o $({NAME.upper()}_OBJS)\n"
                                       f"\t$(CC) -o $@ $^ $({NAME.upper()}_LDLIBS)\n"
                                       f"main.o: CPPFLAGS += $({NAME.upper()}_INCLUDES)\n")
    r = subprocess.run(["make", "-C", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert subprocess.run([tmp_path / "app"]).returncode == 0
    _no_pwned(root)
    _no_pwned(tmp_path)


def test_cmake_configures_the_folder_without_running_anything(hostile, tmp_path):
    root, build = hostile
    r = subprocess.run(["cmake", "-S", str(build), "-B", str(tmp_path / "b"), "-DCMAKE_C_COMPILER=gcc",
                        f"-D{NAME.upper()}_BUILD_SIM=ON"], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    r = subprocess.run(["cmake", "--build", str(tmp_path / "b")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    _no_pwned(root)
    _no_pwned(tmp_path)


def _first_comment_ends_before_code(text: str) -> None:
    """The file starts with one block comment, and the first `*/` is where the code begins."""
    assert text.startswith("/*")
    end = text.index("*/")
    assert text[end + 2:].lstrip("\n").startswith(("#ifndef", "#include")), text[end - 200:end + 50]
    assert "??" not in text[:end] and "\\" not in text[:end]


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_the_c_compiles_and_its_header_comment_cannot_end_early(hostile, tmp_path, cc):
    _, build = hostile
    for ext in (".h", ".c", "_sim.c"):
        _first_comment_ends_before_code((build / f"{NAME}{ext}").read_text())
    trigraphs = ["-trigraphs", "-Wtrigraphs"] if cc == "gcc" else ["-trigraphs"]
    flags = [f for f in STRICT if not f.startswith("-trigraphs") and f != "-Wtrigraphs"] + trigraphs
    r = subprocess.run([cc, *flags, f"-I{build}", str(build / f"{NAME}_sim.c"), str(build / f"{NAME}.c"),
                        "-o", str(tmp_path / "sim"), "-lm"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr


PIECES = ["*/", "/*", "//", "??/", "??=", "\\", "\n", "\r", "\t", "\x00", "\u2028", "é", "*", "/", "?", "a", " "]


def test_comment_text_is_inert_for_every_combination_of_hostile_pieces():
    import itertools
    for k in (1, 2, 3, 4):
        for combo in itertools.product(PIECES, repeat=k):
            out = comment_text("".join(combo))
            assert out.isascii() and out.isprintable(), repr(out)
            for bad in ("*/", "/*", "//", "??", "\\"):
                assert bad not in out, (combo, out)


def _task_spec(unit: str):
    spec = syncgen.load_spec(ROOT / "specs" / "arm2_circle.yaml")
    coords = (TaskCoordinate("x", unit), TaskCoordinate("y", "m"))
    return dataclasses.replace(spec, task=dataclasses.replace(spec.task, coordinates=coords))


def test_free_text_units_cannot_end_a_comment(tmp_path):
    unit = "m */\n#error UNIT_PWNED\n/* ??/\\"
    files = codegen.render(syncgen.design(_task_spec(unit)))
    header = files["arm2_circle.h"].decode()
    assert "UNIT_PWNED" in header           # shown, inert, inside the comment
    for line in header.splitlines():
        assert not line.startswith("#error")
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    r = subprocess.run(["gcc", *STRICT, "-c", str(tmp_path / "arm2_circle.c"), "-o", str(tmp_path / "c.o")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("field, value", [("name", "a\n$(shell x)"), ("name", "../escape"), ("axis", "q 1*/"),
                                          ("real", "int; int pwned")])
def test_a_spec_built_in_code_with_a_non_identifier_name_is_refused(field, value):
    spec = syncgen.load_spec(SPEC)
    d = syncgen.design(spec)
    if field == "name":
        spec = dataclasses.replace(spec, name=value)
    elif field == "real":
        spec = dataclasses.replace(spec, real=value)
    else:
        spec = dataclasses.replace(spec, axes=(dataclasses.replace(spec.axes[0], name=value), *spec.axes[1:]))
    with pytest.raises(SpecError, match="C identifier|float or double"):
        codegen.render(dataclasses.replace(d, spec=spec))


def test_a_matrix_name_from_code_cannot_end_the_header_comment(tmp_path):
    spec = syncgen.load_spec(SPEC)
    d = syncgen.design(spec)
    spec = dataclasses.replace(spec, coupling=dataclasses.replace(spec.coupling, matrix_name="h */\n#error M_PWNED ??/"))
    files = codegen.render(dataclasses.replace(d, spec=spec))
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    _first_comment_ends_before_code(files[f"{NAME}.h"].decode())
    r = subprocess.run(["gcc", *STRICT, "-c", str(tmp_path / f"{NAME}.c"), "-o", str(tmp_path / "c.o")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr


# --- where a build may be written -------------------------------------------------------------

def snapshot(root: Path) -> dict:
    snap = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for entry in dirnames + filenames:
            p = Path(dirpath) / entry
            st = p.lstat()
            data = (os.readlink(p) if p.is_symlink() else
                    hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else None)
            snap[str(p.relative_to(root))] = (st.st_mode, st.st_mtime_ns, data)
    return snap


def _refused(out: Path, *words: str, cwd: Path | None = None) -> None:
    before = snapshot(out.parent)
    r = run_cli("build", str(SPEC), "-o", str(out), cwd=cwd)
    assert r.returncode == 3, (r.returncode, r.stderr)
    assert r.stderr.startswith("syncgen: error:") and "Traceback" not in r.stderr, r.stderr
    for w in words:
        assert w in r.stderr, r.stderr
    assert snapshot(out.parent) == before          # nothing touched, byte for byte


def _previous_build(out: Path) -> Path:
    assert run_cli("build", str(SPEC), "-o", str(out)).returncode == 0
    return out / NAME


def test_a_users_folder_is_not_replaced(tmp_path):
    out = tmp_path / "out"
    mine = out / NAME
    (mine / "src").mkdir(parents=True)
    (mine / "thesis.tex").write_text("years of work")
    (mine / "src" / "main.c").write_text("int main(void) { return 0; }\n")
    _refused(out, "not a syncgen build", str(mine))


def test_an_empty_folder_is_not_replaced(tmp_path):
    (tmp_path / "out" / NAME).mkdir(parents=True)
    _refused(tmp_path / "out", "not a syncgen build")


def test_a_build_with_files_the_user_added_is_not_replaced_and_they_are_named(tmp_path):
    build = _previous_build(tmp_path / "out")
    (build / "notes.txt").write_text("mine")
    (build / ".hidden").write_text("mine too")
    _refused(tmp_path / "out", "'notes.txt'", "'.hidden'")


@pytest.mark.parametrize("damage", ["garbage", "not_json_object", "no_files", "directory", "symlink", "missing"])
def test_a_build_whose_manifest_cannot_be_read_is_not_replaced(tmp_path, damage):
    build = _previous_build(tmp_path / "out")
    manifest = build / "manifest.json"
    if damage == "garbage":
        manifest.write_bytes(b"\xff{not json")
    elif damage == "not_json_object":
        manifest.write_text("[1, 2]")
    elif damage == "no_files":
        manifest.write_text('{"syncgen": "0"}')
    elif damage == "directory":
        manifest.unlink()
        manifest.mkdir()
        (manifest / "x").write_text("mine")
    elif damage == "symlink":
        (tmp_path / "elsewhere.json").write_bytes(manifest.read_bytes())
        manifest.unlink()
        manifest.symlink_to(tmp_path / "elsewhere.json")
    else:
        manifest.unlink()
    _refused(tmp_path / "out", "manifest.json" if damage != "missing" else "not a syncgen build")


def test_a_listed_file_that_became_a_folder_is_not_replaced(tmp_path):
    build = _previous_build(tmp_path / "out")
    (build / f"{NAME}.c").unlink()
    (build / f"{NAME}.c").mkdir()
    (build / f"{NAME}.c" / "precious.txt").write_text("mine")
    _refused(tmp_path / "out", "not regular files", f"'{NAME}.c'")


def test_a_clean_previous_build_is_replaced(tmp_path):
    build = _previous_build(tmp_path / "out")
    (build / f"{NAME}.c").write_text("/* edited */\n")       # a generated file edited: regenerated
    assert run_cli("build", str(SPEC), "-o", str(tmp_path / "out")).returncode == 0
    assert (build / f"{NAME}.c").read_text() != "/* edited */\n"


@pytest.mark.parametrize("kind", ["file", "link_to_file", "link_to_folder", "link_to_build", "dangling_link", "fifo"])
def test_a_non_folder_at_the_target_is_refused(tmp_path, kind):
    out = tmp_path / "out"
    out.mkdir()
    target, other = out / NAME, tmp_path / "other"
    if kind == "file":
        target.write_text("mine")
    elif kind == "link_to_file":
        other.write_text("mine")
        target.symlink_to(other)
    elif kind == "link_to_folder":
        other.mkdir()
        (other / "x.txt").write_text("mine")
        target.symlink_to(other, target_is_directory=True)
    elif kind == "link_to_build":
        _previous_build(other)
        target.symlink_to(other / NAME, target_is_directory=True)
    elif kind == "dangling_link":
        target.symlink_to(tmp_path / "nothing")
    else:
        os.mkfifo(target)
    _refused(out, str(target))


@pytest.mark.parametrize("kind", ["file", "link_to_file", "dangling_link"])
def test_an_out_dir_that_is_not_a_folder_is_an_environment_problem(tmp_path, kind):
    """Through the API (the CLI's own -o parsing is cli.py's): exit 3, syncgen's message, untouched."""
    out, other = tmp_path / "o", tmp_path / "other"
    if kind == "file":
        out.write_text("mine")
    elif kind == "link_to_file":
        other.write_text("mine")
        out.symlink_to(other)
    else:
        out.symlink_to(tmp_path / "nothing")
    before = snapshot(tmp_path)
    with pytest.raises(EnvironmentProblem) as err:
        output.write({"a.txt": b"x", "manifest.json": b"{}"}, out, NAME)
    assert err.value.exit_code == 3 and str(out) in str(err.value)
    assert snapshot(tmp_path) == before


def test_an_out_dir_that_links_to_a_folder_is_used(tmp_path):
    (tmp_path / "real").mkdir()
    (tmp_path / "o").symlink_to(tmp_path / "real", target_is_directory=True)
    assert run_cli("build", str(SPEC), "-o", str(tmp_path / "o")).returncode == 0
    assert (tmp_path / "real" / NAME / "manifest.json").is_file()


def test_an_out_dir_under_a_file_is_an_environment_problem(tmp_path):
    (tmp_path / "f").write_text("mine")
    r = run_cli("build", str(SPEC), "-o", str(tmp_path / "f" / "out"))
    assert r.returncode == 3 and "Traceback" not in r.stderr, r.stderr
    assert (tmp_path / "f").read_text() == "mine"


def test_a_refused_target_leaves_no_temporary_folder(tmp_path):
    out = tmp_path / "out"
    (out / NAME).mkdir(parents=True)
    (out / NAME / "mine.txt").write_text("x")
    assert run_cli("build", str(SPEC), "-o", str(out)).returncode == 3
    assert sorted(p.name for p in out.iterdir()) == [NAME]
    assert re.fullmatch(r"[a-z0-9_]+", NAME)


@pytest.mark.parametrize("folder", ["o;touch MK_DIR_PWNED;", "o`touch MK_DIR_PWNED`", "o$(touch MK_DIR_PWNED)",
                                    "o&&touch MK_DIR_PWNED", "o with space"])
def test_the_make_fragment_refuses_a_folder_the_shell_would_interpret(tmp_path, folder):
    """The fragment's paths come from where make finds it; in a recipe they are shell text."""
    build = tmp_path / folder / NAME
    write = run_cli("build", str(SPEC), "-o", str(tmp_path / folder), cwd=tmp_path)
    assert write.returncode == 0, write.stderr
    app = tmp_path / "app"
    app.mkdir()
    (app / "main.c").write_text("int main(void) { return 0; }\n")
    mk = str(build / f"{NAME}.mk").replace("$", "$$").replace(" ", "\\ ")
    (app / "Makefile").write_text(f"include {mk}\n"
                                  f"app: main.o $({NAME.upper()}_OBJS)\n\t$(CC) -o $@ $^ $({NAME.upper()}_LDLIBS)\n"
                                  f"legacy: main.c $({NAME.upper()}_SRCS)\n"
                                  f"\t$(CC) $({NAME.upper()}_CFLAGS) $({NAME.upper()}_INCLUDES) -o $@ $^ -lm\n")
    for goal in ("app", "legacy"):
        r = subprocess.run(["make", "-C", str(app), goal], capture_output=True, text=True, timeout=120, cwd=app)
        assert r.returncode != 0 and f"{NAME}.mk:" in r.stderr, r.stdout + r.stderr
        assert "shell interprets" in r.stderr or "spaces" in r.stderr or "a space in" in r.stderr, r.stderr
    assert not list(tmp_path.rglob("MK_DIR_PWNED")), list(tmp_path.rglob("MK_DIR_PWNED"))
