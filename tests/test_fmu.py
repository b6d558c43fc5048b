"""The controller as an FMI 2.0 co-simulation FMU (syncgen/emit/fmu.py), checked with FMPy: a valid
model description for every example spec, closed loop through FMPy's FMU2Slave against the ctypes
controller bit for bit, the binary rebuilt from the FMU's own sources, refused step sizes, the
instance life cycle and two interleaved instances.

Two interfaces: a spec without sensors takes q and dq (`plain`: paper4_coupled_control); one with
sensors (`rig`: paper4_coupled_error, the main example) takes the raw encoder counter values
(Integer counts.<axis>, homed through the home.<axis> parameters) and wraps <name>_step_counts. The
closed-loop helpers drive either: for a sensors build the plant's position is quantized into counts
from a counter value just below the wrap, and the native controller is homed with set_position."""

from __future__ import annotations

import ctypes
import dataclasses
import io
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

try:
    import fmpy
except ImportError:              # a test dependency (pyproject's [test] extra), not optional here
    pytest.fail("fmpy is not installed: run the README's set-up command", pytrace=False)
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,  # noqa: E402
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.model_description import read_build_description  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

import syncgen  # noqa: E402
from conftest import ROOT, SPECS  # noqa: E402
from syncgen.emit import fmu as fmu_mod  # noqa: E402
from syncgen.emit import write  # noqa: E402
from syncgen.emit.codegen import render  # noqa: E402


@dataclasses.dataclass
class Built:
    spec: object
    d: object
    fmu: Path            # the .fmu
    build: Path          # the build folder (for syncgen.load)
    unzip: Path          # the FMU extracted
    md: object           # FMPy's model description


def build_fmu(spec_path: Path, tmp: Path, spec=None) -> Built:
    spec = spec or syncgen.load_spec(spec_path)
    d = syncgen.design(spec)
    files = render(d)
    build = write(files, tmp, spec.name)
    path = tmp / fmu_mod.fmu_name(spec.name)
    path.write_bytes(fmu_mod.package_fmu(d, files))
    return Built(spec, d, path, build, Path(extract(str(path), str(tmp / "unzipped"))), read_model_description(str(path)))


@pytest.fixture(scope="module")
def rig(tmp_path_factory) -> Built:
    """The main example: sensors (32-bit counters, observer), so counts in."""
    return build_fmu(ROOT / "specs" / "paper4_coupled_error.yaml", tmp_path_factory.mktemp("rig"))


@pytest.fixture(scope="module")
def plain(tmp_path_factory) -> Built:
    """A spec without sensors: q and dq in."""
    return build_fmu(ROOT / "specs" / "paper4_coupled_control.yaml", tmp_path_factory.mktemp("plain"))


class Log:
    """FMI callbacks whose logger records (status, message)."""

    def __init__(self):
        self.messages: list[tuple[int, str]] = []
        libc = ctypes.CDLL(None)
        libc.calloc.restype, libc.calloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t, ctypes.c_size_t]
        libc.free.argtypes = [ctypes.c_void_p]
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(libc.calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(libc.free)

    def _log(self, env, instance, status, category, message):
        self.messages.append((status, message.decode()))


def sensors(b: Built) -> bool:
    return b.spec.sensors is not None


def homes(spec) -> np.ndarray:
    """The tests' homing positions of a sensors build (where the plant starts): a few hundredths, per axis."""
    return 0.03 * np.arange(1, spec.n + 1)


def first_counts(spec) -> list[int]:
    """The counter values at the start: just below each counter's wrap, which the axes then move through."""
    return [(1 << bits) - 37 - 5 * i for i, bits in enumerate(spec.sensors.counter_bits)]


def int32(u: int) -> int:
    """A counter value (modulo 2^32) as the FMU's Integer: its two's-complement int32."""
    u %= 1 << 32
    return u - (1 << 32) if u >= 1 << 31 else u


def initialize(b: Built, s: FMU2Slave, home=None):
    """setupExperiment, the initialization mode and, for a sensors build, the home parameters set in it
    (`home`: default homes(spec); False: left at their start)."""
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    if sensors(b) and home is not False:
        s.setReal(axis_vrs(b, "home"), list(homes(b.spec) if home is None else home))
    s.exitInitializationMode()


def slave(b: Built, name="a", log: Log | None = None, home=None) -> FMU2Slave:
    s = FMU2Slave(guid=b.md.guid, unzipDirectory=str(b.unzip), modelIdentifier=b.md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate(callbacks=log.callbacks if log else None)
    initialize(b, s, home)
    return s


def refs(b: Built) -> dict[str, int]:
    return {v.name: v.valueReference for v in b.md.modelVariables}


def axis_vrs(b: Built, kind: str) -> list[int]:
    """The value references of `kind`.<component> in order (per axis; ref in the task modes: per task coordinate)."""
    return [v.valueReference for v in b.md.modelVariables if v.name.split(".")[0] == kind]


class Plant:
    """A double integrator per axis, a q'' = tau + load, exact under a torque held over h. For a sensors
    build it starts at homes(spec) and its encoders read first_counts(spec) there; counts() quantizes
    the position to the nearest count, in the counter's direction, modulo 2^counter_bits."""

    def __init__(self, b: Built, scale=1.1):
        spec = b.spec
        self.a = np.array([ax.inertia for ax in spec.axes]) * scale
        self.load = 0.01 * np.cos(np.arange(spec.n))
        self.sensors = spec.sensors
        self.q0 = homes(spec) if sensors(b) else np.zeros(spec.n)
        self.c0 = first_counts(spec) if sensors(b) else None
        self.q = self.q0.copy()
        self.v = np.zeros(spec.n)

    def hold(self, tau, h):
        acc = (np.asarray(tau, dtype=float) + self.load) / self.a
        self.q, self.v = self.q + h * self.v + 0.5 * h * h * acc, self.v + h * acc

    def counts(self) -> list[int]:
        """The raw counter values (0 .. 2^bits - 1) of the current position."""
        sen = self.sensors
        return [(c0 + d * int(np.floor((q - q0) * cpu + 0.5))) % (1 << bits) for q, q0, c0, cpu, bits, d
                in zip(self.q, self.q0, self.c0, sen.counts_per_unit, sen.counter_bits, sen.direction)]


def feed(b: Built, s: FMU2Slave, plant: Plant, ref):
    """The FMU's inputs at a communication point: q and dq, or the counter values; ref, dref = 0."""
    n = b.spec.n
    if sensors(b):
        s.setInteger(axis_vrs(b, "counts"), [int32(c) for c in plant.counts()])
        s.setReal(axis_vrs(b, "ref") + axis_vrs(b, "dref"), list(ref) + [0.0] * n)
    else:
        s.setReal(sum((axis_vrs(b, kind) for kind in ("q", "dq", "ref", "dref")), []),
                  list(plant.q) + list(plant.v) + list(ref) + [0.0] * n)


def outputs(b: Built, s: FMU2Slave) -> tuple[int, np.ndarray, np.ndarray]:
    """status, tau and (sensors) the estimated position then velocity, of the last step."""
    est = np.array(s.getReal(axis_vrs(b, "position") + axis_vrs(b, "velocity")) if sensors(b) else [])
    return s.getInteger([refs(b)["status"]])[0], np.array(s.getReal(axis_vrs(b, "tau"))), est


def reference(spec, offset=0.0) -> np.ndarray:
    return np.linspace(0.2, 0.5, spec.n) + offset


def run_fmu(b: Built, s: FMU2Slave, ref, k: int, n_comm: int, lost_at=None, start=0) -> list[tuple[int, np.ndarray]]:
    """Closed loop through the FMU: n_comm communication steps of k sample times, plant held over each.
    `lost_at`: (communication step, axis) from which that axis's tracking is off."""
    h = k * b.spec.sample_time
    plant, out = Plant(b), []
    tracking_vr = axis_vrs(b, "tracking")
    for i in range(n_comm):
        feed(b, s, plant, ref)
        if lost_at is not None:
            s.setBoolean([tracking_vr[lost_at[1]]], [i < lost_at[0]])
        s.doStep(currentCommunicationPoint=(start + i) * h, communicationStepSize=h)
        out.append(outputs(b, s))
        plant.hold(out[-1][1], h)
    return out


def run_native(b: Built, ref, k: int, n_comm: int, lost_at=None) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """The same loop with syncgen.load's controller stepped k times per communication step: step on q and
    dq, or (sensors) homed with set_position and step_counts on the plant's counter values, held."""
    ctl = syncgen.load(b.build)
    h = k * b.spec.sample_time
    plant, out = Plant(b), []
    dref = np.zeros(b.spec.n)
    if sensors(b):
        for axis, q in enumerate(plant.q0):
            ctl.set_position(axis, q)
    for i in range(n_comm):
        if lost_at is not None:
            ctl.set_tracking_enabled(lost_at[1], i < lost_at[0])
        counts = plant.counts() if sensors(b) else None
        for _ in range(k):
            status, tau = ctl.step_counts(counts, ref, dref) if sensors(b) else ctl.step(plant.q, plant.v, ref, dref)
        state = ctl.get_state()
        est = np.concatenate([state["position"], state["velocity"]]) if sensors(b) else np.zeros(0)
        out.append((status, tau.astype(np.float64), est.astype(np.float64)))      # float -> double is exact
        plant.hold(tau.astype(np.float64), h)
    return out


def assert_bitwise(a, b):
    assert len(a) == len(b)
    for i, ((sa, ta, ea), (sb, tb, eb)) in enumerate(zip(a, b)):
        assert sa == sb, f"status differs at communication step {i}"
        assert np.array_equal(ta.view(np.uint64), tb.view(np.uint64)), f"torques differ at communication step {i}"
        assert np.array_equal(ea.view(np.uint64), eb.view(np.uint64)), f"estimates differ at communication step {i}"


# --- the model description ---------------------------------------------------------------------

@pytest.mark.parametrize("spec_path", SPECS, ids=lambda p: p.stem)
def test_validate_fmu_reports_no_problem_for_every_example_spec(spec_path, tmp_path):
    b = build_fmu(spec_path, tmp_path)
    assert validate_fmu(str(b.fmu)) == []
    assert read_build_description(str(b.fmu), validate=True)[0].modelIdentifier == b.spec.name
    md = b.md
    assert md.fmiVersion == "2.0" and md.coSimulation.canHandleVariableCommunicationStepSize
    assert float(md.defaultExperiment.stepSize) == b.spec.sample_time
    names = {v.name: v for v in md.modelVariables}
    vrs = [v.valueReference for v in md.modelVariables]
    supervised = b.spec.supervision is not None
    assert len(set(vrs)) == len(vrs) == 6 * b.spec.n + 2 + (2 * b.spec.n if sensors(b) else 0) + supervised
    vr = fmu_mod.value_references(b.spec.n, sensors(b), supervised)
    if supervised:           # the supervisor's flags out
        assert (names["fault_flags"].type, names["fault_flags"].causality) == ("Integer", "output")
        assert names["fault_flags"].valueReference == vr["fault_flags"]
    for ax in b.spec.axes:
        if sensors(b):       # counts in, homed by a parameter, estimates out; no q, dq
            assert f"q.{ax.name}" not in names and f"dq.{ax.name}" not in names
            assert (names[f"counts.{ax.name}"].type, names[f"counts.{ax.name}"].causality) == ("Integer", "input")
            home = names[f"home.{ax.name}"]
            assert (home.type, home.causality, home.variability, home.unit) == ("Real", "parameter", "fixed",
                                                                               ax.position_unit)
            assert names[f"position.{ax.name}"].unit == ax.position_unit
            assert names[f"velocity.{ax.name}"].unit == ax.velocity_unit
            assert {names[f"{k}.{ax.name}"].causality for k in ("position", "velocity")} == {"output"}
        else:
            assert names[f"q.{ax.name}"].unit == ax.position_unit
            assert names[f"dq.{ax.name}"].unit == ax.velocity_unit
            assert not any(nm.split(".")[0] in ("counts", "home", "position", "velocity") for nm in names)
        assert names[f"tau.{ax.name}"].unit == ax.effort_unit and names[f"tau.{ax.name}"].causality == "output"
        assert names[f"tracking.{ax.name}"].type == "Boolean"
    assert names["status"].type == "Integer" and names["steps"].causality == "output"
    assert names["status"].valueReference == vr["status"] and names["steps"].valueReference == vr["steps"]
    assert axis_vrs(b, "tau") == [vr["tau"] + i for i in range(b.spec.n)]
    assert len(axis_vrs(b, "ref")) == len(axis_vrs(b, "dref")) == b.spec.n
    with zipfile.ZipFile(b.fmu) as zf:     # the controller's own bytes, unchanged
        files = render(b.d)
        assert zf.read(f"sources/{b.spec.name}.c") == files[f"{b.spec.name}.c"]
        assert zf.read(f"sources/{b.spec.name}.h") == files[f"{b.spec.name}.h"]
        assert f"binaries/linux64/{b.spec.name}.so" in zf.namelist()


@pytest.mark.parametrize("which", ["plain", "rig"])
def test_linear_axes_declare_metres_and_newtons(which, request):
    b = request.getfixturevalue(which)
    spec = b.spec
    axes = tuple(dataclasses.replace(ax, motion="linear") if i % 2 else ax for i, ax in enumerate(spec.axes))
    d = dataclasses.replace(b.d, spec=dataclasses.replace(spec, axes=axes))
    content = fmu_mod.fmu_files(d, render(b.d))
    md = read_model_description(io.BytesIO(fmu_mod.zip_bytes(content)))
    units = {u.name for u in md.unitDefinitions}
    assert units == {"rad", "rad/s", "N m", "m", "m/s", "N"}
    names = {v.name: v.unit for v in md.modelVariables}
    position, velocity = ("home", "velocity") if sensors(b) else ("q", "dq")
    assert names[f"{position}.{axes[1].name}"] == "m" and names[f"tau.{axes[1].name}"] == "N"
    assert names[f"{velocity}.{axes[1].name}"] == "m/s"
    assert names[f"{position}.{axes[0].name}"] == "rad" and names[f"tau.{axes[0].name}"] == "N m"
    if sensors(b):
        assert names[f"position.{axes[1].name}"] == "m" and names[f"position.{axes[0].name}"] == "rad"


def test_task_modes_name_the_reference_after_the_task_coordinates(tmp_path):
    spec = syncgen.load_spec(ROOT / "specs" / "gantry2_task.yaml")
    model = syncgen.spec.model
    spec = dataclasses.replace(spec, task=dataclasses.replace(spec.task, coordinates=()))    # unnamed
    d = syncgen.design(spec)
    files = render(d)
    plain = read_model_description(io.BytesIO(fmu_mod.zip_bytes(fmu_mod.fmu_files(d, files))))
    assert [v.name for v in plain.modelVariables if v.name.startswith("ref.")] == [f"ref.h{k + 1}" for k in range(spec.n)]
    coords = (model.TaskCoordinate("x", "m"), model.TaskCoordinate("tilt", "mrad"))[:spec.n]
    named = dataclasses.replace(d, spec=dataclasses.replace(spec, task=dataclasses.replace(spec.task, coordinates=coords)))
    path = tmp_path / "named.fmu"
    path.write_bytes(fmu_mod.zip_bytes(fmu_mod.fmu_files(named, files)))
    assert validate_fmu(str(path)) == []
    units = {v.name: v.unit for v in read_model_description(str(path)).modelVariables}
    assert units["ref.x"] == "m" and units["dref.x"] == "m/s" and units["ref.tilt"] == "mrad"
    assert units["dref.tilt"] == "mrad/s" and units[f"q.{spec.axes[0].name}"] == spec.axes[0].position_unit


def test_the_fmu_is_reproducible_and_its_guid_follows_the_controller(rig, plain, tmp_path):
    for b in (rig, plain):
        files = render(b.d)
        assert fmu_mod.package_fmu(b.d, files) == b.fmu.read_bytes()     # no timestamp, no temporary path
    other = syncgen.design(syncgen.load_spec(ROOT / "specs" / "paper4_sync.yaml"))
    assert len({fmu_mod.guid(other, render(other)), rig.md.guid, plain.md.guid}) == 3


def test_the_home_parameters_start_at_the_specs_initial_position(rig):
    spec = dataclasses.replace(rig.spec, simulation=dataclasses.replace(rig.spec.simulation,
                                                                         initial_position=(0.5, -1.25, 1e-5, 3.0)))
    d = dataclasses.replace(rig.d, spec=spec)
    md = read_model_description(io.BytesIO(fmu_mod.zip_bytes(fmu_mod.fmu_files(d, render(rig.d)))))
    starts = {v.name: v.start for v in md.modelVariables}
    assert [float(starts[f"home.{ax.name}"]) for ax in spec.axes] == [0.5, -1.25, 1e-5, 3.0]
    assert rig.spec.simulation.initial_position in ((), (0.0,) * rig.spec.n)                  # the rig: none given
    assert [float(v.start) for v in rig.md.modelVariables if v.name.startswith("home.")] == [0.0] * rig.spec.n
    wrapper = fmu_mod.fmu_files(d, render(rig.d))[f"sources/{spec.name}_fmu.c"].decode()
    assert "home_start[FMU_N] = { 0.5, -1.25, 1e-05, 3.0 }" in wrapper


@pytest.mark.parametrize("cc", ["gcc", "clang"])
@pytest.mark.parametrize("spec_name", ["paper4_coupled_error", "paper4_finite_time", "paper4_coupled_control"])
def test_the_wrapper_compiles_warning_free(spec_name, cc, tmp_path):
    """Sensors (double; float with 16-bit counters) and without: each variant of the wrapper, strict."""
    if shutil.which(cc) is None:
        pytest.fail(f"{cc} is not installed: run the README's set-up command")
    d = syncgen.design(syncgen.load_spec(ROOT / "specs" / f"{spec_name}.yaml"))
    src = tmp_path / "sources"
    src.mkdir()
    for path, data in fmu_mod.fmu_files(d, render(d)).items():
        if path.startswith("sources/"):
            (src / path.removeprefix("sources/")).write_bytes(data)
    proc = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wconversion", "-Wshadow",
                           "-fPIC", "-shared", "-O2", f"-I{src}", str(src / f"{spec_name}.c"),
                           str(src / f"{spec_name}_fmu.c"), "-o", str(tmp_path / "x.so"), "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0 and not proc.stderr, proc.stderr


# --- closed loop -------------------------------------------------------------------------------

@pytest.mark.parametrize("spec_name", ["paper4_coupled_error", "paper4_coupled_control", "paper4_finite_time"])
def test_closed_loop_through_fmpy_equals_the_native_controller_bit_for_bit(spec_name, tmp_path):
    """Double and float alike: the FMU converts each double input to the real type as numpy does
    (round to nearest) and each result back exactly, and both binaries are compiled with the same
    flags (no contraction), so even a float spec matches bit for bit. paper4_coupled_control takes q
    and dq; paper4_coupled_error (32-bit counters) and paper4_finite_time (float, 16-bit) take counts:
    homed through home.<axis> / set_position, starting just below the counter's wrap (32-bit: Integers
    that are negative, then small), estimates compared too."""
    b = build_fmu(ROOT / "specs" / f"{spec_name}.yaml", tmp_path)
    assert sensors(b) == (spec_name != "paper4_coupled_control")
    ref, k, n_comm = reference(b.spec), 7, 120
    s = slave(b)
    got = run_fmu(b, s, ref, k, n_comm, lost_at=(60, 0))
    assert s.getReal([refs(b)["steps"]]) == [float(k * n_comm)]
    s.terminate()
    s.freeInstance()
    assert_bitwise(got, run_native(b, ref, k, n_comm, lost_at=(60, 0)))
    assert any(np.any(tau != 0) for _, tau, _ in got)
    if sensors(b):
        # the counters wrapped, and the estimated position followed the plant through the wrap
        plant = Plant(b)
        h = k * b.spec.sample_time
        bits = b.spec.sensors.counter_bits
        wrapped, errors = [False] * b.spec.n, []
        for _, tau, est in got:
            before = plant.counts()
            errors.append(np.abs(est[:b.spec.n] - plant.q))      # the estimate from these counts
            plant.hold(tau, h)
            wrapped = [w or c0 - c > 1 << (nb - 1) for w, c, c0, nb in zip(wrapped, plant.counts(), before, bits)]
        assert all(wrapped), wrapped
        count = 1.0 / np.array(b.spec.sensors.counts_per_unit)
        assert np.all(errors[-1] < 50 * count + 1e-3 * np.abs(plant.q)), (errors[-1], count)


def test_a_binary_rebuilt_from_the_fmus_sources_gives_the_same_torques(rig, tmp_path):
    ref, k, n_comm = reference(rig.spec), 5, 80
    s = slave(rig)
    expected = run_fmu(rig, s, ref, k, n_comm)
    s.terminate()
    s.freeInstance()
    # FMPy's own build (CMake, from modelDescription's SourceFiles) and clang on sources/
    for how in ("fmpy", "clang"):
        unzip = tmp_path / how
        shutil.copytree(rig.unzip, unzip)
        shutil.rmtree(unzip / "binaries")
        if how == "fmpy":
            if shutil.which("cmake") is None:
                pytest.fail("cmake is not installed: run the README's set-up command")
            from fmpy.build import build_platform_binary
            (tmp_path / "cmake-build").mkdir()
            build_platform_binary(unzip, tmp_path / "cmake-build")
        else:
            src, out = unzip / "sources", unzip / "binaries" / "linux64"
            out.mkdir(parents=True)
            subprocess.run(["clang", "-std=c99", "-O2", "-fPIC", "-shared", f"-I{src}", str(src / f"{rig.spec.name}.c"),
                            str(src / f"{rig.spec.name}_fmu.c"), "-o", str(out / f"{rig.spec.name}.so"), "-lm"],
                           check=True)
        rebuilt = dataclasses.replace(rig, unzip=unzip)
        s = slave(rebuilt, name=how)
        assert_bitwise(run_fmu(rebuilt, s, ref, k, n_comm), expected)
        s.terminate()
        s.freeInstance()


# --- the step size -----------------------------------------------------------------------------

def test_a_step_within_ulps_of_a_multiple_is_accepted(tmp_path):
    """The rig at 35 kHz: 2e-4 / (1/35000) is 7.000000000000001 and 0.1 / (1/35000) 3500.0000000000005
    in double (1e-3 / (1/35000) happens to round to 35 exactly): each is k steps, counted as integers."""
    text = (ROOT / "specs" / "paper4_coupled_error.yaml").read_text().replace(
        "sample_time: 28.5e-6", "sample_time: 2.857142857142857e-05")
    spec = syncgen.loads_spec(text, source=str(tmp_path / "rig35k.yaml"))
    b = build_fmu(None, tmp_path, spec=spec)
    steps = ((2e-4, 7), (1e-3, 35), (0.1, 3500))
    assert [h / spec.sample_time == k for h, k in steps] == [False, True, False]
    s = slave(b)
    total = 0
    for h, k in steps:
        s.doStep(currentCommunicationPoint=total * spec.sample_time, communicationStepSize=h)
        total += k
        assert s.getReal([refs(b)["steps"]]) == [float(total)]
    s.freeInstance()


@pytest.mark.parametrize("factor", [1.5, 0.5, 0.0, -1.0, float("nan"), float("inf"), 10 * (1 + 1e-9)])
def test_a_step_that_is_not_a_multiple_of_the_sample_time_is_refused_and_changes_nothing(rig, factor):
    log = Log()
    s = slave(rig, log=log)
    ref = reference(rig.spec)
    ts = rig.spec.sample_time
    with pytest.raises(FMICallException) as err:
        s.doStep(currentCommunicationPoint=0.0, communicationStepSize=factor * ts)
    assert err.value.status == 3                     # fmi2Error
    assert log.messages and log.messages[-1][0] == 3
    assert "integer multiple of the controller's sample time" in log.messages[-1][1], log.messages
    assert s.getReal([refs(rig)["steps"]]) == [0.0]
    # the instance is as before the refused call: the loop from here equals a fresh one
    assert_bitwise(run_fmu(rig, s, ref, 3, 10), run_native(rig, ref, 3, 10))
    s.freeInstance()


def test_a_communication_point_that_skips_an_interval_is_refused(rig):
    log = Log()
    s = slave(rig, log=log)
    h = 4 * rig.spec.sample_time
    s.doStep(currentCommunicationPoint=0.0, communicationStepSize=h)
    with pytest.raises(FMICallException):
        s.doStep(currentCommunicationPoint=3 * h, communicationStepSize=h)
    assert "does not continue the previous step" in log.messages[-1][1]
    s.doStep(currentCommunicationPoint=h, communicationStepSize=h)
    assert s.getReal([refs(rig)["steps"]]) == [8.0]
    s.freeInstance()


def test_a_wrong_guid_is_refused(rig):
    log = Log()
    s = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=str(rig.unzip),
                  modelIdentifier=rig.spec.name, instanceName="x")
    with pytest.raises(Exception):
        s.instantiate(callbacks=log.callbacks)
    assert "GUID" in log.messages[-1][1]
    s.freeLibrary()


# --- life cycle and instances ------------------------------------------------------------------

@pytest.mark.parametrize("which", ["rig", "plain"])
def test_instantiate_reset_terminate_and_free_repeatedly(which, request):
    """Reset restores every variable's start (the home parameters too) and the controller's
    initialization; for a sensors build the new initialization homes again (initialize sets home)."""
    b = request.getfixturevalue(which)
    ref, k, n = reference(b.spec), 4, 25
    expected = run_native(b, ref, k, n)
    for _ in range(3):
        s = slave(b)
        for _ in range(3):
            assert_bitwise(run_fmu(b, s, ref, k, n), expected)
            s.terminate()
            with pytest.raises(FMICallException):       # no step after terminate
                s.doStep(currentCommunicationPoint=n * k * b.spec.sample_time,
                         communicationStepSize=k * b.spec.sample_time)
            s.reset()
            assert s.getReal([refs(b)["steps"]] + axis_vrs(b, "tau")) == [0.0] * (1 + b.spec.n)
            if sensors(b):
                assert s.getReal(axis_vrs(b, "home")) == [0.0] * b.spec.n           # the start again
                assert s.getReal(axis_vrs(b, "position") + axis_vrs(b, "velocity")) == [0.0] * (2 * b.spec.n)
                assert s.getInteger(axis_vrs(b, "counts")) == [0] * b.spec.n
            initialize(b, s)
        s.terminate()
        s.freeInstance()


@pytest.mark.parametrize("which", ["rig", "plain"])
def test_two_instances_interleaved_give_the_same_torques_as_each_alone(which, request):
    rig = request.getfixturevalue(which)
    k, n = 3, 40
    refs_ = (reference(rig.spec), reference(rig.spec, offset=0.3))
    alone = [run_native(rig, r, k, n) for r in refs_]
    a, b = slave(rig, "a"), slave(rig, "b")            # one shared library, two instances
    h = k * rig.spec.sample_time
    plants = [Plant(rig), Plant(rig)]
    got = ([], [])
    for i in range(n):
        for j in ((0, 1) if i % 2 else (1, 0)):          # alternate which goes first
            s, p = (a, b)[j], plants[j]
            feed(rig, s, p, refs_[j])
            s.doStep(currentCommunicationPoint=i * h, communicationStepSize=h)
            got[j].append(outputs(rig, s))
            p.hold(got[j][-1][1], h)
    for j in range(2):
        assert_bitwise(got[j], alone[j])
    a.freeInstance()
    b.freeInstance()


# --- encoder counts in (sensors) ---------------------------------------------------------------

def test_a_counter_value_from_2_31_up_is_a_negative_integer_and_gives_the_native_torques(rig):
    """A 32-bit counter through 2^31, then (after a reset) through 2^32, the wrap: the Integers jump
    from 2^31 - 1 to -2^31, then from -1 to 0; the FMU takes (uint32_t)value, so its torques and
    estimates equal the native controller's fed the uint32 values, bit for bit, and the estimated
    position is the counts moved since the first (homed at 0)."""
    n = rig.spec.n
    assert set(rig.spec.sensors.counter_bits) == {32}
    ref, dref, k = reference(rig.spec), np.zeros(n), 2
    h = k * rig.spec.sample_time
    count = 1.0 / np.array(rig.spec.sensors.counts_per_unit)
    s = slave(rig, home=[0.0] * n)
    for through in (1 << 31, 1 << 32):
        ctl = syncgen.load(rig.build)
        for axis in range(n):
            ctl.set_position(axis, 0.0)
        signs = set()
        for i in range(400):
            counts = [(through - 900 + 5 * axis + 4 * i) % (1 << 32) for axis in range(n)]
            ints = [int32(u) for u in counts]
            signs.update(x < 0 for x in ints)
            s.setInteger(axis_vrs(rig, "counts"), ints)
            s.setReal(axis_vrs(rig, "ref"), list(ref))
            assert s.getInteger(axis_vrs(rig, "counts")) == ints
            s.doStep(currentCommunicationPoint=i * h, communicationStepSize=h)
            for _ in range(k):
                status, tau = ctl.step_counts(counts, ref, dref)
            state = ctl.get_state()
            assert_bitwise([outputs(rig, s)], [(status, tau, np.concatenate([state["position"], state["velocity"]]))])
        assert signs == {True, False}
        position, velocity = np.split(outputs(rig, s)[2], 2)
        assert np.all(np.abs(position - 4 * 399 * count) < 40 * count), position / count      # 1596 counts moved
        assert np.all((velocity > 0) & (velocity < 2 * 4 * count / h)), velocity    # forward, 4 counts per 2 Ts
        s.reset()
        initialize(rig, s, home=[0.0] * n)
    s.freeInstance()


def test_the_home_parameters_are_applied_when_initialization_ends_and_are_fixed(rig):
    """Default home (the start), another home, a home set when stepping (refused), a non-finite home
    (the initialization refused) and a new home after reset: each step's estimates equal the native
    controller homed the same way."""
    n = rig.spec.n
    counts = first_counts(rig.spec)
    ref, dref, h = reference(rig.spec), np.zeros(n), rig.spec.sample_time

    def check(s, home):
        ctl = syncgen.load(rig.build)
        for axis, q in enumerate(home):
            ctl.set_position(axis, q)
        for i in range(20):
            c = [(x + 3 * i) % (1 << 32) for x in counts]
            s.setInteger(axis_vrs(rig, "counts"), [int32(x) for x in c])
            s.setReal(axis_vrs(rig, "ref"), list(ref))
            s.doStep(currentCommunicationPoint=i * h, communicationStepSize=h)
            status, tau = ctl.step_counts(c, ref, dref)
            state = ctl.get_state()
            assert_bitwise([outputs(rig, s)], [(status, tau, np.concatenate([state["position"], state["velocity"]]))])
        return s.getReal(axis_vrs(rig, "position"))

    log = Log()
    s = slave(rig, log=log, home=False)                 # the start: 0
    assert s.getReal(axis_vrs(rig, "home")) == [0.0] * n
    assert np.all(np.abs(check(s, [0.0] * n)) < 0.05)
    with pytest.raises(FMICallException):
        s.setReal(axis_vrs(rig, "home")[:1], [1.0])
    assert "fixed" in log.messages[-1][1]
    assert s.getReal(axis_vrs(rig, "home")) == [0.0] * n
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal(axis_vrs(rig, "home"), [1.0, float("nan"), 2.0, 3.0])
    with pytest.raises(FMICallException):
        s.exitInitializationMode()
    assert "not finite" in log.messages[-1][1]
    home = [1.0, -2.0, 0.25, 1e3]
    s.setReal(axis_vrs(rig, "home"), home)
    s.exitInitializationMode()
    assert np.all(np.abs(np.array(check(s, home)) - np.array(home)) < 0.05)
    s.freeInstance()


HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
#include "fmi2Functions.h"
static void logger(fmi2ComponentEnvironment e, fmi2String name, fmi2Status status, fmi2String c, fmi2String m, ...)
{ (void)e; (void)c; printf("log %s %d: %s\n", name, (int)status, m); }
int main(int argc, char **argv)
{
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    const fmi2ValueReference ref_vr = REF_VR, tau_vr = TAU_VR;
    int rep, i;
    for (rep = 0; rep < 3 && argc > 1; ++rep) {
        fmi2Component a = fmi2Instantiate("a", fmi2CoSimulation, argv[1], "", &cb, fmi2False, fmi2False);
        fmi2Component b = fmi2Instantiate("b", fmi2CoSimulation, argv[1], "", &cb, fmi2False, fmi2False);
        fmi2Real r = 0.5, ta = 0.0, tb = 0.0;
        if ((a == NULL) || (b == NULL)) return 2;
        fmi2SetupExperiment(a, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        fmi2SetupExperiment(b, fmi2False, 0.0, 0.0, fmi2False, 0.0);
        fmi2EnterInitializationMode(a); fmi2EnterInitializationMode(b);
        fmi2ExitInitializationMode(a); fmi2ExitInitializationMode(b);
        fmi2SetReal(a, &ref_vr, 1, &r);
        for (i = 0; i < 50; ++i) {
            if (fmi2DoStep(a, i * 3 * TS, 3 * TS, fmi2True) != fmi2OK) return 3;
            if (fmi2DoStep(b, i * 3 * TS, 3 * TS, fmi2True) != fmi2OK) return 3;
        }
        if (fmi2DoStep(a, 50 * 3 * TS, 1.5 * TS, fmi2True) != fmi2Error) return 4;
        fmi2GetReal(a, &tau_vr, 1, &ta);
        fmi2GetReal(b, &tau_vr, 1, &tb);
        printf("tau %.17g %.17g\n", ta, tb);
        fmi2Reset(a);
        fmi2Terminate(a); fmi2Terminate(b);
        fmi2FreeInstance(a); fmi2FreeInstance(b);
    }
    return 0;
}
"""


@pytest.mark.parametrize("which", ["rig", "plain"])
def test_the_c_api_under_valgrind_two_instances_no_leak_no_error(which, request, tmp_path):
    """Straight C, no FMPy: instantiate two instances, step them, a refused step, reset, terminate,
    free, three times; memcheck finds no error and no leak (the memory is the callbacks'). The rig
    (sensors) at its start values: counts 0 held, homed at home's start."""
    rig = request.getfixturevalue(which)
    if shutil.which("valgrind") is None:
        pytest.fail("valgrind is not installed: run the README's set-up command")
    src = rig.unzip / "sources"
    vr = refs(rig)
    (tmp_path / "main.c").write_text(HARNESS)
    exe = tmp_path / "harness"
    subprocess.run(["gcc", "-std=c99", "-g", "-O1", f"-I{src}", f"-DREF_VR={vr['ref.' + rig.spec.axes[0].name]}u",
                    f"-DTAU_VR={vr['tau.' + rig.spec.axes[0].name]}u", f"-DTS={rig.spec.sample_time!r}",
                    str(tmp_path / "main.c"), str(src / f"{rig.spec.name}.c"), str(src / f"{rig.spec.name}_fmu.c"),
                    "-o", str(exe), "-lm"], check=True)
    proc = subprocess.run(["valgrind", "--error-exitcode=9", "--leak-check=full", "--errors-for-leak-kinds=all",
                           str(exe), rig.md.guid], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "ERROR SUMMARY: 0 errors" in proc.stderr and "All heap blocks were freed" in proc.stderr, proc.stderr
    lines = [line for line in proc.stdout.splitlines() if line.startswith("tau ")]
    assert len(set(lines)) == 1 and len(lines) == 3                   # every repetition alike
    ta, tb = map(float, lines[0].split()[1:])
    assert ta != tb                                                   # a's reference moved only a
    assert proc.stdout.count("integer multiple of the controller's sample time") == 3


def test_without_the_fmi_headers_the_error_says_where_they_come_from(rig, tmp_path, monkeypatch):
    monkeypatch.delenv("SYNCGEN_FMI2_HEADERS", raising=False)
    with pytest.raises(syncgen.EnvironmentProblem, match="fmi2Functions.h"):
        fmu_mod.fmu_files(rig.d, render(rig.d), headers_dir=tmp_path)
    monkeypatch.setattr(fmu_mod.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(syncgen.EnvironmentProblem, match="pip install fmpy"):
        fmu_mod.headers_folder()


def test_fmpy_simulate_fmu_steps_it_whose_step_sizes_are_differences_of_times(rig):
    """FMPy's high-level simulate_fmu forms each step as (n+1) h - n h: off k by several ulps of k at
    later times (9.9999999999999876 for k = 10 near 10 ms), within the ulps of the times: accepted."""
    ts, k, n = rig.spec.sample_time, 10, 400
    names = [f"ref.{ax.name}" for ax in rig.spec.axes]
    signal = np.array([(0.0, *reference(rig.spec))], dtype=[("time", float)] + [(nm, float) for nm in names])
    result = fmpy.simulate_fmu(str(rig.fmu), stop_time=n * k * ts, output_interval=k * ts, input=signal,
                               output=["steps", "status", f"tau.{rig.spec.axes[0].name}"])
    assert result["steps"][-1] == k * n and set(result["status"]) == {0}
    assert np.all(np.diff(result["steps"]) == k)
    log = Log()
    s = slave(rig, log=log)
    h = k * ts
    for i in range(n):
        s.doStep(currentCommunicationPoint=i * h, communicationStepSize=(i + 1) * h - i * h)
    with pytest.raises(FMICallException):            # still refused after n steps: 1e-9 is no rounding
        s.doStep(currentCommunicationPoint=n * h, communicationStepSize=h * (1 + 1e-9))
    assert s.getReal([refs(rig)["steps"]]) == [float(k * n)]
    s.freeInstance()


def test_a_supervised_fmu_reports_a_trip_through_status_and_fault_flags_and_reset_clears_it(tmp_path):
    b = build_fmu(ROOT / "specs" / "gantry2_supervised.yaml", tmp_path)
    assert refs(b)["fault_flags"] == fmu_mod.value_references(b.spec.n, True, True)["fault_flags"]
    s = slave(b)
    h = b.spec.sample_time
    plant = Plant(b)
    try:
        for i in range(3):                                   # at rest on the reference: quiet
            feed(b, s, plant, plant.q)
            s.doStep(currentCommunicationPoint=i * h, communicationStepSize=h)
            assert outputs(b, s)[0] == 0 and s.getInteger([refs(b)["fault_flags"]]) == [0]
        counts = plant.counts()
        counts[1] = (counts[1] + 1000) % (1 << 32)           # a count jump no motion makes (limit 400)
        s.setInteger(axis_vrs(b, "counts"), [int32(c) for c in counts])
        s.doStep(currentCommunicationPoint=3 * h, communicationStepSize=h)
        flags = s.getInteger([refs(b)["fault_flags"]])[0]
        assert outputs(b, s)[0] == 3 and flags & 0x4, flags      # the encoder bit (the 1 mm jump racks it too)
        s.reset()
        initialize(b, s)
        assert s.getInteger([refs(b)["fault_flags"]]) == [0]
    finally:
        s.terminate()
        s.freeInstance()
