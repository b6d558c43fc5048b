"""The data model of a spec: the frozen dataclasses that `spec.load` returns, and their enums.

Every field is already checked when one of these exists (loader.py and scenario.py read and check; docs/spec.md
documents each key). Nothing here reads YAML.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .dynamics import Dynamics


class Mode(str, enum.Enum):
    TRACKING = "tracking"
    SYNC = "sync"
    COUPLED_ERROR = "coupled_error"
    COUPLED_CONTROL = "coupled_control"
    TASK = "task"
    TASK_SYNC = "task_sync"
    TASK_COUPLED_ERROR = "task_coupled_error"


TASK_MODES = (Mode.TASK, Mode.TASK_SYNC, Mode.TASK_COUPLED_ERROR)
MATRIX_MODES = (Mode.SYNC, Mode.COUPLED_ERROR, Mode.COUPLED_CONTROL, Mode.TASK_SYNC, Mode.TASK_COUPLED_ERROR)
NAMED_MATRICES = ("hadamard", "common_difference")
SETTLING_BAND = 0.02       # settling: |e_k| stays within 2% of |e_k(0)| (metrics.py)
SUBSTEPS_PER_PERIOD = 20  # the validation simulation's RK4 steps per period of the fastest transmission (Plant)
STEADY_WINDOW = 1.0        # s: steady-state, sync and saturation figures are taken over the last second


class Law(str, enum.Enum):
    LINEAR = "linear"
    SLIDING = "sliding"
    FINITE_TIME = "finite_time"


# What each kind of axis measures and drives in: (position, velocity, torque or force, inertia or mass).
UNITS = {"rotary": ("rad", "rad/s", "N m", "kg m^2"), "linear": ("m", "m/s", "N", "kg")}


@dataclass(frozen=True)
class Axis:
    name: str
    inertia: float                 # nominal a_k: kg m^2 (rotary) or kg (linear)
    torque_limit: float | None     # N m (rotary) or N (linear), None: unlimited
    motion: str = "rotary"         # rotary | linear: sets the units of everything on this axis

    @property
    def position_unit(self) -> str:
        return UNITS[self.motion][0]

    @property
    def velocity_unit(self) -> str:
        return UNITS[self.motion][1]

    @property
    def effort_unit(self) -> str:
        """The unit of the drive's command: N m (torque) on a rotary axis, N (force) on a linear one."""
        return UNITS[self.motion][2]

    @property
    def inertia_unit(self) -> str:
        return UNITS[self.motion][3]


@dataclass(frozen=True)
class ConvergenceLaw:
    type: Law
    gain: tuple[float, ...]        # K (linear, finite_time) or U (sliding), per component
    rho: float | None              # finite_time exponent, 0 < rho < 1
    boundary_layer: tuple[float, ...] | None   # phi per component; None: none
    discretization = "explicit"    # not a field (an explicit law's meaning is unchanged): see ImplicitLaw


@dataclass(frozen=True)
class ImplicitLaw(ConvergenceLaw):
    """A sliding law with `discretization: implicit` (docs/derivation.md, "Implicit sliding mode"). A
    subclass, not a field of ConvergenceLaw, because the build's identity hashes every field of the spec
    (emit/identity.py): an explicit law, every spec written before the key, keeps its meaning and bytes."""
    discretization: str = "implicit"
    compensation: str = "observer"   # observer: rhat by the loop's observer; one_sample: rhat[k] = r[k-1]


@dataclass(frozen=True)
class Loop:
    """One loop on a control error e_z: sigma = C e_z + de_z, observer gain L, law Psi."""
    C: tuple[float, ...]
    law: ConvergenceLaw
    observer_gain: tuple[float, ...]


@dataclass(frozen=True)
class Coupling:
    mode: Mode
    matrix: tuple[tuple[float, ...], ...] | None   # T, resolved to numbers
    matrix_name: str | None                         # the named construction, if one was used
    alpha: tuple[float, ...] | None
    lam: float | None                               # the spec's `lambda`
    formulation: str | None = None                  # coupled_control: neutral_free (default) | paper


@dataclass(frozen=True)
class StepDisturbance:
    at: float
    torque: tuple[float, ...]


@dataclass(frozen=True)
class Plant:
    inertia_scale: tuple[float, ...]
    viscous: tuple[float, ...]
    coulomb: tuple[float, ...]
    coupling_stiffness: float
    load: tuple[float, ...]
    step_disturbance: StepDisturbance | None
    dynamics: Dynamics | None = None   # simulation.plant.dynamics: M(q), V(q) (spec/dynamics.py)
    # compliant (two-mass) drives, per axis, reflected to the axis's position unit (docs/spec.md): of the true
    # inertia a s, load_inertia sits behind a transmission of this stiffness and damping; 0: a rigid axis.
    # Empty tuples (a Plant built in code): every axis rigid.
    load_inertia: tuple[float, ...] = ()
    stiffness: tuple[float, ...] = ()
    damping: tuple[float, ...] = ()
    encoder: tuple[str, ...] = ()          # motor | load: the side the measured position comes from

    def compliant(self, k: int) -> bool:
        """Whether axis k is a two-mass drive (a load inertia behind a transmission)."""
        return bool(self.load_inertia) and self.load_inertia[k] > 0

    @property
    def any_compliant(self) -> bool:
        return any(v > 0 for v in self.load_inertia)

    def two_mass(self, k: int, true_inertia: float) -> tuple[float, float, float, float]:
        """(J_m, J_l, stiffness, damping) of compliant axis k whose true inertia (a s) is `true_inertia`."""
        j_l = self.load_inertia[k]
        return true_inertia - j_l, j_l, self.stiffness[k], self.damping[k] if self.damping else 0.0

    def fastest_rate(self, k: int, true_inertia: float) -> float:
        """rad/s: the largest |s| of the transmission's relative motion s^2 + c s + omega_r^2 = 0 (omega_r the
        first resonance, c = d (1/J_m + 1/J_l)); 0 for a rigid axis."""
        if not self.compliant(k):
            return 0.0
        j_m, j_l, stiff, damp = self.two_mass(k, true_inertia)
        inv = 1.0 / j_m + 1.0 / j_l
        omega2, c = stiff * inv, damp * inv
        if c * c <= 4.0 * omega2:
            return omega2 ** 0.5
        return 0.5 * (c + (c * c - 4.0 * omega2) ** 0.5)

    def substeps(self, true_inertia: tuple[float, ...], ts: float) -> int:
        """RK4 steps per sample in the validation simulation: at least SUBSTEPS_PER_PERIOD per period 2 pi / rate
        of the fastest transmission (1: every axis rigid)."""
        rate = max((self.fastest_rate(k, a) for k, a in enumerate(true_inertia)), default=0.0)
        return max(1, math.ceil(SUBSTEPS_PER_PERIOD * ts * rate / (2 * math.pi) - 1e-9))


@dataclass(frozen=True)
class Reference:
    type: str                      # constant | sine
    value: tuple[float, ...]       # constant: the value; sine: the amplitude
    frequency: float               # Hz (sine)
    offset: tuple[float, ...] = ()     # sine: value = offset + amplitude sin(2 pi f t + phase)
    phase: tuple[float, ...] = ()      # sine: rad


@dataclass(frozen=True)
class Task:
    """The task function h(q) of the task modes: expressions in the axis names, or h = matrix q."""
    h: tuple[str, ...] | None
    matrix: tuple[tuple[float, ...], ...] | None
    constants: tuple[tuple[str, float], ...]
    domain: tuple[tuple[float, float], ...]     # per axis; (-inf, inf) where not declared
    coordinates: tuple[TaskCoordinate, ...] = ()  # name and unit of each h_k (empty: h1.., unit "")


@dataclass(frozen=True)
class TaskCoordinate:
    """One task coordinate h_k: its name (an identifier) and unit (free text such as m or rad)."""
    name: str
    unit: str


@dataclass(frozen=True)
class Event:
    at: float
    axis: int
    tracking: str | None = None    # lost | restored: the axis's tracking controller (set_tracking_enabled)
    fault: str | None = None       # drive_lost | encoder_frozen | jam | binding: the machine breaks (plant or sensor)
    torque: float = 0.0            # jam: a load torque on the axis from `at` on; binding: the friction's growth, torque per second


FAULTS = ("drive_lost", "encoder_frozen", "jam", "binding")


@dataclass(frozen=True)
class Uncertainty:
    """Ranges for `verify --sweep`: (plant key, low, high), drawn uniformly per axis."""
    ranges: tuple[tuple[str, float, float], ...]
    seed: int


@dataclass(frozen=True)
class DesignSweep:
    """The spec's `sweep` section: ranges of factors on its gains, drawn by `verify --sweep N`,
    and the two gains of the pass/fail map that `verify --plot DIR` draws on a grid x grid lattice."""
    gains: tuple[tuple[str, float, float], ...]    # (gain key such as control.law.K, low, high factor)
    map: tuple[str, str] | None                    # (x, y) gain keys of the map; None: no map
    grid: int = 8                                  # map cells per side


@dataclass(frozen=True)
class Simulation:
    duration: float
    plant: Plant
    reference: Reference
    events: tuple[Event, ...]
    record_interval: float
    uncertainty: Uncertainty = Uncertainty((), 1)
    initial_position: tuple[float, ...] = ()    # q(0); empty: all zero


ESTIMATORS = ("observer", "pll", "difference")
COUNTER_BITS = (16, 32)


@dataclass(frozen=True)
class Sensors:
    """The top-level `sensors` section: what the firmware hands the controller (raw values of a hardware
    encoder counter per axis) and how the controller estimates velocity from them (docs/derivation.md)."""
    counts_per_unit: tuple[float, ...]   # counts per rad (rotary) or per m (linear), after any gear
    counter_bits: tuple[int, ...]        # 16 | 32: the counter's width; it wraps modulo 2^bits
    direction: tuple[int, ...]           # +1: the count rises with the axis's position; -1: it falls
    estimator: str                       # observer | pll | difference
    bandwidth: tuple[float, ...]         # rad/s: the estimator's bandwidth, per axis

    def count(self, k: int) -> float:
        """One count of axis k, in its position unit."""
        return 1.0 / self.counts_per_unit[k]


@dataclass(frozen=True)
class SyncEffort:
    """The sync-effort warning: the spread of the torques, max_k tau_k/L_k - min_k tau_k/L_k (L_k the torque
    limits), above `fraction` for longer than `time` raises a warning flag (not a fault)."""
    fraction: float      # in (0, 2)
    time: float          # s, >= sample_time


@dataclass(frozen=True)
class Supervision:
    """The `supervision` section: the limits the generated step watches and what it does when one trips."""
    following_error: tuple[float, ...] | None   # per axis (per task coordinate in the task modes): |e_k| above it trips
    sync_error: float | None                    # max_k e_k - min_k e_k above it trips (not in the task modes)
    count_jump: tuple[int, ...] | None          # per axis, counts in one sample above which the encoder is implausible (needs sensors)
    action: str                                 # brake | zero_torque
    brake_rate: float                           # 1/s: the brake's torque is -sat(a_k * brake_rate * w_k)
    sync_effort: SyncEffort | None = None


SUPERVISION_ACTIONS = ("brake", "zero_torque")
BRAKE_RATE = 20.0        # default supervision.brake_rate, 1/s (|w| falls to 1% in ln(100)/20 = 0.23 s unsaturated)


RIPPLE_MAX = 0.1       # default acceptance.torque_ripple_max: peak-to-peak, a fraction of the torque limit
SATURATION_MAX = 0.01  # default acceptance.saturation_max: fraction of the last second at the limit
TRIP_TIME_MAX = 0.005  # default acceptance.trip_time_max: s from a fault event to the supervisor's trip
REST_TIME_MAX = 0.5    # default acceptance.rest_time_max: s from the trip until every axis is at rest
# the classical margins of each loop broken at the plant input (check/margins.py), the defaults a control
# engineer accepts for a servo loop
SENSITIVITY_PEAK_MAX = 2.0   # default acceptance.sensitivity_peak_max: Ms = max |1 / (1 + L)|
PHASE_MARGIN_MIN = 45.0      # default acceptance.phase_margin_min, deg
GAIN_MARGIN_MIN = 6.0        # default acceptance.gain_margin_min, dB, up and down
DELAY_MARGIN_MIN = 2.0       # default acceptance.delay_margin_min, samples


@dataclass(frozen=True)
class Acceptance:
    settling_time_max: float | None
    steady_state_error_max: float | None
    sync_error_max: float | None
    peak_error_max: float | None
    torque_ripple_max: float = RIPPLE_MAX     # steady-state quantization ripple (p-p) / torque limit
    saturation_max: float = SATURATION_MAX    # fraction of the last second any axis sits at its limit
    velocity_error_max: float | None = None   # RMS of the velocity estimate's error; None: the default
    recovery_time_max: float | None = None    # s from an event back within the band, before the next cause
    trip_time_max: float = TRIP_TIME_MAX      # s from a fault event to the supervisor's trip (supervision only)
    rest_time_max: float = REST_TIME_MAX      # s from the trip until every axis is at rest (supervision only)
    sensitivity_peak_max: float = SENSITIVITY_PEAK_MAX
    phase_margin_min: float = PHASE_MARGIN_MIN
    gain_margin_min: float = GAIN_MARGIN_MIN
    delay_margin_min: float = DELAY_MARGIN_MIN


@dataclass(frozen=True)
class Spec:
    name: str
    description: str
    sample_time: float
    real: str
    axes: tuple[Axis, ...]
    dob_gain: tuple[float, ...] | None
    coupling: Coupling
    control: Loop
    sync: Loop | None              # coupled_control: the sync loop
    simulation: Simulation
    acceptance: Acceptance
    source: str                    # file name, for messages
    sha256: str                    # of the spec file's bytes
    lines: tuple[tuple[str, int], ...] = ()
    task: Task | None = None       # the task modes' h(q)
    sweep: DesignSweep | None = None   # the `sweep` section: gain ranges and the pass/fail map
    sensors: Sensors | None = None     # the `sensors` section: encoder counts in, velocity estimated inside
    supervision: Supervision | None = None   # the `supervision` section: the limits the step watches, its trip

    @property
    def n(self) -> int:
        return len(self.axes)

    def line_of(self, path: str) -> int | None:
        return nearest_line(dict(self.lines), path)


def nearest_line(lines: dict[str, int], path: str) -> int | None:
    """The line of `path` in the spec file, or of its nearest enclosing key that has one."""
    while path:
        if path in lines:
            return lines[path]
        cut = max(path.rfind("."), path.rfind("["))
        path = path[:cut] if cut > 0 else ""
    return None
