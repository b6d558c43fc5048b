"""The package layout is the architecture: the import contracts in pyproject.toml hold (import-linter),
the contracts can fail, every module and function stays small enough to read in one sitting, and the
public import paths the README and docs show keep working."""

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINT = [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command; "
        "sys.argv = ['lint-imports', '--no-logo', '--no-cache']; lint_imports_command()"]
STAGES = ("spec", "synthesis", "emit", "check", "toolchain")


def lint(root: Path) -> subprocess.CompletedProcess:
    return subprocess.run(LINT, cwd=root, capture_output=True, text=True, timeout=300,
                          env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(root)})


def test_import_contracts_hold():
    proc = lint(ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "0 broken" in proc.stdout


@pytest.mark.parametrize("module, line, broken", [
    # emission reaching into the design stage at run time (it gets the Design handed in)
    ("emit/codegen.py", "from ..synthesis import law as _law", "stages import downwards only"),
    # the version taken from the package, whose __init__ imports the whole API
    ("emit/codegen.py", "from .. import __version__ as _v", "stages import downwards only"),
    # reading the spec must not pull in CasADi
    ("spec/model.py", "import casadi as _ca", "reading the spec needs no CasADi"),
    # the spec stage imports nothing of the others
    ("spec/reader.py", "from ..toolchain import cc as _cc", "stages import downwards only"),
])
def test_a_wrong_import_breaks_a_contract(tmp_path, module, line, broken):
    shutil.copytree(ROOT / "syncgen", tmp_path / "syncgen")
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    target = tmp_path / "syncgen" / module
    text = target.read_text()
    anchor = "\nfrom __future__ import annotations\n"
    assert anchor in text
    target.write_text(text.replace(anchor, anchor + line + "\n", 1))
    proc = lint(tmp_path)
    assert proc.returncode != 0, proc.stdout
    assert broken in proc.stdout.replace("\n", " ") and "BROKEN" in proc.stdout


def test_every_stage_says_what_it_owns_and_may_import():
    for stage in STAGES:
        doc = ast.get_docstring(ast.parse((ROOT / "syncgen" / stage / "__init__.py").read_text()))
        assert doc and "Owns:" in doc and "May import:" in doc, stage


def python_files():
    return sorted((ROOT / "syncgen").rglob("*.py"))


def test_no_module_over_400_lines_no_function_over_80():
    long_modules, long_functions = [], []
    for path in python_files():
        text = path.read_text()
        if len(text.splitlines()) > 400:
            long_modules.append(f"{path.relative_to(ROOT)}: {len(text.splitlines())} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                if length > 80:
                    long_functions.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}: {length} lines")
    assert not long_modules and not long_functions, long_modules + long_functions


def test_public_import_paths():
    import syncgen
    import syncgen.spec
    for name in ("load", "load_spec", "loads_spec", "design", "build", "check_build", "simulate", "verify",
                 "SpecError", "SyncgenError", "EnvironmentProblem", "__version__"):
        assert hasattr(syncgen, name), name
    for name in ("load", "loads", "named_matrix", "Spec", "Mode", "Law"):
        assert hasattr(syncgen.spec, name), name
    assert callable(syncgen.verify) and callable(syncgen.simulate)


def test_no_api_name_shadows_a_stage():
    """`import syncgen.<stage>.<module>` works for every module: no name the package exports (such as
    the function syncgen.design) hides a stage's package."""
    import importlib
    import types

    import syncgen
    for stage in STAGES:
        assert isinstance(getattr(syncgen, stage), types.ModuleType), stage
        for path in sorted((ROOT / "syncgen" / stage).glob("*.py")):
            if path.stem != "__init__":
                name = f"syncgen.{stage}.{path.stem}"
                exec(f"import {name} as _m", {})          # the statement form, which walks attributes
                assert importlib.import_module(name).__name__ == name


def test_docs_name_no_file_outside_the_project():
    for path in python_files() + [ROOT / "README.md", *(ROOT / "docs").glob("*.md")]:
        assert "shared/" not in path.read_text(), path
