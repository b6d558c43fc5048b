"""Code emission: the build folder of a design (`<name>.h/.c`, the validation simulation, the
CMake and Make fragments, the manifest), rendered from `templates/` and written atomically.

Owns: the table of outputs and the templates' context (`codegen`), C literal formatting (`ctext`),
the atomic, locked write of a build folder (`output`).
May import: `syncgen.spec` (the model), `syncgen.errors`, `syncgen.version`; Jinja2 and numpy.
Never YAML or CasADi, and never the design stage at run time: the `Design` it renders is handed in.
"""

from .codegen import COULOMB_WIDTH, render
from .output import MANIFEST, stale_files, write

__all__ = ["COULOMB_WIDTH", "MANIFEST", "render", "stale_files", "write"]
