"""syncgen: synchronized multi-axis motion controllers, from a YAML spec to verified C99.

Library API (the CLI is a thin layer over it):
    spec = syncgen.load_spec("specs/paper4_coupled_error.yaml")
    d = syncgen.design(spec)
    syncgen.build(spec, "generated")        # writes generated/<name>/
    report = syncgen.verify(spec)           # checks with figures and verdicts
    result = syncgen.simulate(spec)         # compiled validation simulation and its metrics
    ctl = syncgen.load("generated/<name>")  # the generated C through ctypes: init/step/set_tracking_enabled
"""

from .api import build, check_build, simulate, verify
from .synthesis import design
from .errors import EnvironmentProblem, SpecError, SyncgenError
from .spec import load as load_spec, loads as loads_spec
from .toolchain.ccontroller import load
from .version import __version__

__all__ = ["__version__", "SyncgenError", "SpecError", "EnvironmentProblem", "load_spec", "loads_spec",
           "design", "build", "check_build", "simulate", "verify", "load"]
