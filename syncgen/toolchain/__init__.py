"""The toolchain: the C compilers syncgen runs, and the generated C loaded back into Python.

Owns: finding and running the system compiler (`cc`), the Cortex-M4F cross build and its footprint
(`target`), the step's instructions counted under QEMU (`qemu_count`) and a cycle estimate from
them (`m4cycles`), and the generated controller through ctypes (`ccontroller`, `syncgen.load`).
May import: `syncgen.errors` and numpy; nothing of the other stages (it runs C, it does not make it).
"""

from .cc import CompileError, PORTABLE, STRICT, compile_c, find_cc

__all__ = ["PORTABLE", "STRICT", "CompileError", "compile_c", "find_cc"]
