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
