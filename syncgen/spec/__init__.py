"""Reading the spec: YAML text to a validated, frozen `Spec` (format v1, docs/spec.md).

Owns: the YAML loader with line numbers and strict scalars (`yamlload`), checked values at YAML
paths (`reader`), the format's controller part (`loader`) with the `task` section (`task`) and the
coupling matrices (`matrix`), its `simulation` and `acceptance` sections (`scenario`) with the validation
plant's rigid-body dynamics (`dynamics`), the names a
spec may not take (`names`), the frozen data model (`model`), the JSON Schema (`schema`) and its
short messages (`schemamsg`).
May import: `syncgen.errors` and PyYAML, jsonschema; nothing of the other stages.
"""

from .loader import *  # noqa: F401,F403  syncgen.spec.load, syncgen.spec.Spec, syncgen.spec.Mode, ...
from .loader import __all__  # noqa: F401
