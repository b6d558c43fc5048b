"""The generated controller, compiled and called from Python (ctypes): for tests and for users'
own plant models in the loop. `syncgen.load` is this module's `load`.

    ctl = syncgen.load("generated/paper4")     # compiles <name>.c with the host's C compiler if needed
    ctl.init(); status, tau = ctl.step(q, dq, ref, dref)    # numpy arrays (or sequences) of n values
    ctl.set_tracking_enabled(0, False)
    ctl.set_position(0, 0.0); status, tau = ctl.step_counts(counts, ref, dref)   # with a sensors section
    ctl.fault_flags(); ctl.fault_axis(0); ctl.clear_fault()   # with a supervision section (status 3: a fault)

The arrays are converted to the controller's real type (float32 for real: float): what runs is the
generated C itself, bit for bit what a firmware build with the same compiler flags computes.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import re
import tempfile
from pathlib import Path

import numpy as np

from .cc import PORTABLE, STRICT, compile_c

_CACHE = Path(tempfile.gettempdir()) / "syncgen-ctypes"
TRAVEL_WORD = 1 << 24      # the state's travel count is travel_hi x 2^24 + travel_lo, 0 <= travel_lo < 2^24


class Controller:
    """One instance of a generated controller: a C state struct owned by this object."""

    def __init__(self, lib: ctypes.CDLL, name: str, n: int, n_states: int, real: str, sensors: bool = False,
                 n_flags: int = 0):
        self.name, self.n, self.n_states, self.sensors, self.n_flags = name, n, n_states, sensors, n_flags
        self._ct = ctypes.c_float if real == "float" else ctypes.c_double
        self.dtype = np.float32 if real == "float" else np.float64
        ct = self._ct

        class State(ctypes.Structure):
            _fields_ = [("x", ct * n_states), ("started", ct * n_states), ("enabled", ct * n)] + (
                [("counts", ctypes.c_uint32 * n), ("travel_hi", ctypes.c_int32 * n), ("travel_lo", ctypes.c_int32 * n),
                 ("home", ct * n),
                 ("position", ct * n), ("velocity", ct * n), ("counting", ctypes.c_int)] if sensors else []) + (
                [("flags", ct * n_flags), ("effort_time", ct)] if n_flags else [])

        self._State = State
        self.state = State()
        arr = np.ctypeslib.ndpointer(dtype=self.dtype, flags="C_CONTIGUOUS")
        self._init = getattr(lib, f"{name}_init")
        self._init.argtypes = [ctypes.POINTER(State)]
        self._init.restype = None
        self._step = getattr(lib, f"{name}_step")
        self._step.argtypes = [ctypes.POINTER(State), arr, arr, arr, arr, arr]
        self._step.restype = ctypes.c_int
        self._enable = getattr(lib, f"{name}_set_tracking_enabled")
        self._enable.argtypes = [ctypes.POINTER(State), ctypes.c_int, ctypes.c_int]
        self._enable.restype = None
        if sensors:
            counts = np.ctypeslib.ndpointer(dtype=np.uint32, flags="C_CONTIGUOUS")
            self._step_counts = getattr(lib, f"{name}_step_counts")
            self._step_counts.argtypes = [ctypes.POINTER(State), counts, arr, arr, arr]
            self._step_counts.restype = ctypes.c_int
            self._set_position = getattr(lib, f"{name}_set_position")
            self._set_position.argtypes = [ctypes.POINTER(State), ctypes.c_int, ct]
            self._set_position.restype = None
        if n_flags:
            self._fault_flags = getattr(lib, f"{name}_fault_flags")
            self._fault_flags.argtypes = [ctypes.POINTER(State)]
            self._fault_flags.restype = ctypes.c_uint
            self._fault_axis = getattr(lib, f"{name}_fault_axis")
            self._fault_axis.argtypes = [ctypes.POINTER(State), ctypes.c_int]
            self._fault_axis.restype = ctypes.c_uint
            self._clear_fault = getattr(lib, f"{name}_clear_fault")
            self._clear_fault.argtypes = [ctypes.POINTER(State)]
            self._clear_fault.restype = None
        self._lib = lib
        self.init()

    def init(self) -> None:
        self._init(ctypes.byref(self.state))

    def step(self, q, dq, ref, dref) -> tuple[int, np.ndarray]:
        args = [self._vector(arg, v) for arg, v in (("q", q), ("dq", dq), ("ref", ref), ("dref", dref))]
        tau = np.zeros(self.n, dtype=self.dtype)
        status = self._step(ctypes.byref(self.state), *args, tau)
        return int(status), tau

    def step_counts(self, counts, ref, dref) -> tuple[int, np.ndarray]:
        """One step from raw counter values (taken modulo 2^32, as a uint32_t)."""
        raw = np.asarray(counts, dtype=np.int64).ravel()
        if raw.size != self.n:
            raise ValueError(f"{self.name}.step_counts: counts has {raw.size} values; expected {self.n}, one per axis")
        c = np.ascontiguousarray(raw % (1 << 32), dtype=np.uint32)
        args = [self._vector(arg, v) for arg, v in (("ref", ref), ("dref", dref))]
        tau = np.zeros(self.n, dtype=self.dtype)
        status = self._step_counts(ctypes.byref(self.state), c, *args, tau)
        return int(status), tau

    def set_position(self, axis: int, q: float) -> None:
        self._set_position(ctypes.byref(self.state), int(axis), float(q))

    def _vector(self, arg: str, value) -> np.ndarray:
        """`value` as the C step's array of n reals; a caller's mistake raises TypeError/ValueError naming `arg`."""
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(f"{self.name}.step: {arg} must be {self.n} numbers (one per axis), "
                            f"got {type(value).__name__} {value!r:.80}") from None
        if arr.size != self.n or arr.ndim > 1 and max(arr.shape) != arr.size:
            raise ValueError(f"{self.name}.step: {arg} has {arr.size} value{'s' if arr.size != 1 else ''} "
                             f"(shape {arr.shape}); expected {self.n}, one per axis")
        return np.ascontiguousarray(arr.reshape(self.n), dtype=self.dtype)

    def fault_flags(self) -> int:
        return int(self._fault_flags(ctypes.byref(self.state)))

    def fault_axis(self, axis: int) -> int:
        return int(self._fault_axis(ctypes.byref(self.state), int(axis)))

    def clear_fault(self) -> None:
        self._clear_fault(ctypes.byref(self.state))

    def set_tracking_enabled(self, axis: int, enabled: bool) -> None:
        self._enable(ctypes.byref(self.state), int(axis), int(bool(enabled)))

    # the raw state, for tests that compare with the CasADi function
    def get_state(self) -> dict[str, np.ndarray]:
        out = {f: np.array(getattr(self.state, f), dtype=self.dtype) for f in ("x", "started", "enabled")}
        if self.sensors:
            out.update({f: np.array(getattr(self.state, f), dtype=self.dtype) for f in ("home", "position", "velocity")})
            hi, lo = np.array(self.state.travel_hi, dtype=np.int64), np.array(self.state.travel_lo, dtype=np.int64)
            out.update(counts=np.array(self.state.counts, dtype=np.uint32), travel=hi * TRAVEL_WORD + lo,
                       travel_hi=hi, travel_lo=lo, counting=int(self.state.counting))
        if self.n_flags:
            out.update(flags=np.array(self.state.flags, dtype=self.dtype),
                       effort_time=np.array([self.state.effort_time], dtype=self.dtype))
        return out

    def set_travel(self, axis: int, travel: int) -> None:
        """Write the state's travel count (counts since homing) of `axis`, for tests."""
        hi, lo = divmod(int(travel), TRAVEL_WORD)
        self.state.travel_hi[axis], self.state.travel_lo[axis] = hi, lo

    def set_state(self, x, started, enabled, flags=None, effort_time=None) -> None:
        for field, value in (("x", x), ("started", started), ("enabled", enabled), ("flags", flags)):
            if value is None:
                continue
            arr = getattr(self.state, field)
            for i, v in enumerate(np.asarray(value, dtype=float).ravel()):
                arr[i] = v
        if effort_time is not None:
            self.state.effort_time = float(np.asarray(effort_time, dtype=float).ravel()[0])


def load(build_dir: str | Path, cc: str | None = None) -> Controller:
    """Compile (once per content) and load the controller in `build_dir` (a `syncgen build` output)."""
    build_dir = Path(build_dir)
    manifest = json.loads((build_dir / "manifest.json").read_text())
    name = manifest["name"]
    header = (build_dir / f"{name}.h").read_text()
    n = int(re.search(rf"#define {name.upper()}_N_AXES (\d+)", header).group(1))
    nx = int(re.search(rf"#define {name.upper()}_N_STATES (\d+)", header).group(1))
    src = build_dir / f"{name}.c"
    digest = hashlib.sha256(src.read_bytes() + header.encode() + (cc or "").encode()).hexdigest()[:16]
    _CACHE.mkdir(parents=True, exist_ok=True)
    lib_path = _CACHE / f"lib{name}-{digest}.so"
    if not lib_path.exists():
        tmp = lib_path.with_suffix(f".tmp{id(lib_path)}")
        compile_c([src], tmp, cc=cc, flags=STRICT + PORTABLE + ("-O2", "-fPIC", "-shared", f"-I{build_dir}"))
        tmp.replace(lib_path)
    sensors = re.search(rf"\bint {name}_step_counts\(", header) is not None
    flags = re.search(rf"#define {name.upper()}_N_FLAGS (\d+)", header)
    return Controller(ctypes.CDLL(str(lib_path)), name, n, nx, manifest["real"], sensors,
                      int(flags.group(1)) if flags else 0)
