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


# Figures a test measured (fuzz counts, sanitizer and valgrind summaries, ...): printed in the run's
# closing summary with `pytest --figures` (CI's log shows them); a quiet run prints nothing of them,
# and a failing test shows its own in its captured output.
FIGURES: list[str] = []


def pytest_addoption(parser):
    parser.addoption("--figures", action="store_true", default=False,
                     help="print the figures tests measured (fuzz counts, valgrind summaries, ...) at the end")


@pytest.fixture
def figure():
    """figure(text): record `text` for the closing summary (`pytest --figures`); shown with -s too."""
    def record(text: str) -> None:
        print(text)
        FIGURES.append(text.strip())
    return record


def pytest_terminal_summary(terminalreporter, config):
    if FIGURES and config.getoption("--figures"):
        terminalreporter.section("measured figures")
        for line in FIGURES:
            terminalreporter.write_line(line)
