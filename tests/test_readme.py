"""The README opens with the two set-up commands, and .ci/run runs exactly those."""

import re

from conftest import ROOT


def test_ci_runs_the_readme_commands():
    readme = (ROOT / "README.md").read_text()
    install, tests = re.findall(r"```sh\n(.*?)\n```", readme, re.S)[:2]
    assert readme.index(install) < readme.index("---")       # they open the README
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert install in ci and tests in ci
    assert "syncgen build specs/paper4_coupled_error.yaml" in install and "pytest" in tests
