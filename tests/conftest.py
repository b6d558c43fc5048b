import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SPECS = sorted((ROOT / "specs").glob("*.yaml"))
COMPILERS = ["gcc", "clang"]


@pytest.fixture(params=COMPILERS)
def compiler(request):
    """Each C compiler the project promises to build warning-free with (CI installs them)."""
    if shutil.which(request.param) is None:
        pytest.fail(f"{request.param} is not installed: run the README's set-up command")
    return request.param


# Figures a test measured (fuzz counts, sanitizer and valgrind summaries, ...): printed at the end of
# every run, `pytest -q` included, so CI's log shows them.
FIGURES: list[str] = []


@pytest.fixture
def figure():
    """figure(text): print `text` now (with -s) and in the run's closing summary."""
    def record(text: str) -> None:
        print(text)
        FIGURES.append(text.strip())
    return record


def pytest_terminal_summary(terminalreporter):
    if FIGURES:
        terminalreporter.section("measured figures")
        for line in FIGURES:
            terminalreporter.write_line(line)
