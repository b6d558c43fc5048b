"""Code emission: the build folder of a design (`<name>.h/.c`, the validation simulation, the
CMake and Make fragments, the manifest), rendered from `templates/` and written atomically.

Owns: the table of outputs and the templates' context (`codegen`), C literal formatting and inert
comment text (`ctext`), the comments' prose, units and sample period (`docs`), a build's identity from
the spec's meaning (`identity`), the atomic, locked write of a build folder that replaces only a
previous syncgen build (`output`), and the controller as an FMI 2.0 co-simulation FMU (`fmu`: model
description, wrapper, archive).
May import: `syncgen.spec` (the model), `syncgen.toolchain` (the FMU's binary), `syncgen.errors`,
`syncgen.version`; Jinja2 and numpy.
Never YAML or CasADi, and never the design stage at run time: the `Design` it renders is handed in.
"""

from .codegen import COULOMB_WIDTH, render, with_files
from .output import MANIFEST, stale_files, write

__all__ = ["COULOMB_WIDTH", "MANIFEST", "render", "stale_files", "with_files", "write"]
