"""The design stage: from a validated `Spec` to a `Design` (CasADi).

Owns: the matrices T, S, Omega and their regularity checks, the derived control step as one
casadi.Function (`law`, derivation in docs/derivation.md), structured matrix products such as the
fast Walsh-Hadamard transform (`structure`), the task map h(q) and its Jacobian over the domain
(`taskspace`, `expr`: the spec's safe expression language), and the C text of the step's kernel,
emitted from the SX graph (`cemit`), or for many axes built in stages (`staged`) and written as loops
(`rolled`, `loops`, `loopstages`); the validation plant's rigid-body dynamics: M(q), C(q, dq) dq and
g(q) by AD, M's symmetry and positive definiteness over the domain, and their C (`dynamics`).
May import: `syncgen.spec`, `syncgen.emit.ctext` (C literals), `syncgen.errors`; CasADi and numpy.
"""

from .law import COND_HARD, COND_WARN, Design, Regularity, StateBlock, design

__all__ = ["COND_HARD", "COND_WARN", "Design", "Regularity", "StateBlock", "design"]
