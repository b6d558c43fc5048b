"""What identifies a build: the spec's meaning, not its file.

The generated C, make and CMake files name the spec only by this identity: the sha256 of the
validated, normalized `Spec` written as canonical JSON, without where it came from (`source`,
`sha256`, `lines`), without `description` (free text that changes nothing syncgen generates) and
without the validation scenario (`simulation`, `acceptance`, `sweep`: the controller is the same
whatever it is tested against; the simulation's own constants are in `<name>_sim.c`). A
comment, a reformatting, a renamed or moved file, `1e-4` written `0.0001`: the same meaning, the
same bytes. The file's name and the sha256 of its bytes are provenance, kept in manifest.json only
(nothing copied from the environment reaches a file that a compiler, make or cmake reads).
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import math

from ..spec.model import Spec

# provenance and free text, and the validation scenario (simulation, acceptance, sweep): none of them
# changes the controller, so none of them may change its identity (firmware change control)
NOT_MEANING = ("source", "sha256", "lines", "description", "simulation", "acceptance", "sweep")


def _plain(value):
    """JSON-ready: enums by value, tuples as lists, non-finite floats as strings."""
    if isinstance(value, enum.Enum):
        return _plain(value.value)
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    return value


def canonical_json(spec: Spec) -> str:
    """The spec's meaning as canonical JSON (sorted keys, no spaces, floats in shortest round trip)."""
    meaning = {k: v for k, v in dataclasses.asdict(spec).items() if k not in NOT_MEANING}
    return json.dumps(_plain(meaning), sort_keys=True, separators=(",", ":"), allow_nan=False)


def meaning_sha256(spec: Spec) -> str:
    return hashlib.sha256(canonical_json(spec).encode("utf-8")).hexdigest()


def generation_id(spec: Spec, syncgen_version: str, casadi_version: str) -> str:
    """Eight hex digits that <name>.c checks against <name>.h: the generator, CasADi and the meaning."""
    text = f"{syncgen_version}:{casadi_version}:{meaning_sha256(spec)}"
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:8]
