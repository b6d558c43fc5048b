"""The controller as an FMI 2.0 co-simulation FMU (syncgen/emit/fmu.py), checked with FMPy: a valid
model description for every example spec, closed loop through FMPy's FMU2Slave against the ctypes
controller bit for bit, the binary rebuilt from the FMU's own sources, refused step sizes, the
instance life cycle and two interleaved instances."""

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
    return build_fmu(ROOT / "specs" / "paper4_coupled_error.yaml", tmp_path_factory.mktemp("rig"))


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


def slave(b: Built, name="a", log: Log | None = None) -> FMU2Slave:
    s = FMU2Slave(guid=b.md.guid, unzipDirectory=str(b.unzip), modelIdentifier=b.md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate(callbacks=log.callbacks if log else None)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s


def refs(b: Built) -> dict[str, int]:
    return {v.name: v.valueReference for v in b.md.modelVariables}


def axis_vrs(b: Built, kind: str) -> list[int]:
    """The value references of `kind`.<component> in order (per axis; ref in the task modes: per task coordinate)."""
    return [v.valueReference for v in b.md.modelVariables if v.name.split(".")[0] == kind]


class Plant:
    """A double integrator per axis, a q'' = tau + load, exact under a torque held over h."""

    def __init__(self, spec, scale=1.1):
        self.a = np.array([ax.inertia for ax in spec.axes]) * scale
        self.load = 0.01 * np.cos(np.arange(spec.n))
        self.q = np.zeros(spec.n)
        self.v = np.zeros(spec.n)

    def hold(self, tau, h):
        acc = (np.asarray(tau, dtype=float) + self.load) / self.a
        self.q, self.v = self.q + h * self.v + 0.5 * h * h * acc, self.v + h * acc


def reference(spec, offset=0.0) -> np.ndarray:
    return np.linspace(0.2, 0.5, spec.n) + offset


def run_fmu(b: Built, s: FMU2Slave, ref, k: int, n_comm: int, lost_at=None, start=0) -> list[tuple[int, np.ndarray]]:
    """Closed loop through the FMU: n_comm communication steps of k sample times, plant held over each.
    `lost_at`: (communication step, axis) from which that axis's tracking is off."""
    h = k * b.spec.sample_time
    plant, out = Plant(b.spec), []
    q_vr, dq_vr, ref_vr, dref_vr, tau_vr = (axis_vrs(b, kind) for kind in ("q", "dq", "ref", "dref", "tau"))
    tracking_vr = axis_vrs(b, "tracking")
    status_vr = refs(b)["status"]
    for i in range(n_comm):
        s.setReal(q_vr + dq_vr + ref_vr + dref_vr, list(plant.q) + list(plant.v) + list(ref) + [0.0] * b.spec.n)
        if lost_at is not None:
            s.setBoolean([tracking_vr[lost_at[1]]], [i < lost_at[0]])
        s.doStep(currentCommunicationPoint=(start + i) * h, communicationStepSize=h)
        tau = np.array(s.getReal(tau_vr))
        out.append((s.getInteger([status_vr])[0], tau))
        plant.hold(tau, h)
    return out


def run_native(b: Built, ref, k: int, n_comm: int, lost_at=None) -> list[tuple[int, np.ndarray]]:
    """The same loop with syncgen.load's controller stepped k times per communication step."""
    ctl = syncgen.load(b.build)
    h = k * b.spec.sample_time
    plant, out = Plant(b.spec), []
    for i in range(n_comm):
        if lost_at is not None:
            ctl.set_tracking_enabled(lost_at[1], i < lost_at[0])
        for _ in range(k):
            status, tau = ctl.step(plant.q, plant.v, ref, np.zeros(b.spec.n))
        out.append((status, tau.astype(np.float64)))      # float -> double is exact
        plant.hold(tau.astype(np.float64), h)
    return out


def assert_bitwise(a, b):
    assert len(a) == len(b)
    for i, ((sa, ta), (sb, tb)) in enumerate(zip(a, b)):
        assert sa == sb, f"status differs at communication step {i}"
        assert np.array_equal(ta.view(np.uint64), tb.view(np.uint64)), f"torques differ at communication step {i}"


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
    for ax in b.spec.axes:
        assert names[f"q.{ax.name}"].unit == ax.position_unit
        assert names[f"dq.{ax.name}"].unit == ax.velocity_unit
        assert names[f"tau.{ax.name}"].unit == ax.effort_unit and names[f"tau.{ax.name}"].causality == "output"
        assert names[f"tracking.{ax.name}"].type == "Boolean"
    assert names["status"].type == "Integer" and names["steps"].causality == "output"
    assert len(axis_vrs(b, "ref")) == len(axis_vrs(b, "dref")) == b.spec.n
    with zipfile.ZipFile(b.fmu) as zf:     # the controller's own bytes, unchanged
        files = render(b.d)
        assert zf.read(f"sources/{b.spec.name}.c") == files[f"{b.spec.name}.c"]
        assert zf.read(f"sources/{b.spec.name}.h") == files[f"{b.spec.name}.h"]
        assert f"binaries/linux64/{b.spec.name}.so" in zf.namelist()


def test_linear_axes_declare_metres_and_newtons(rig):
    spec = rig.spec
    axes = tuple(dataclasses.replace(ax, motion="linear") if i % 2 else ax for i, ax in enumerate(spec.axes))
    d = dataclasses.replace(rig.d, spec=dataclasses.replace(spec, axes=axes))
    content = fmu_mod.fmu_files(d, render(rig.d))
    md = read_model_description(io.BytesIO(fmu_mod.zip_bytes(content)))
    units = {u.name for u in md.unitDefinitions}
    assert units == {"rad", "rad/s", "N m", "m", "m/s", "N"}
    names = {v.name: v.unit for v in md.modelVariables}
    assert names[f"q.{axes[1].name}"] == "m" and names[f"tau.{axes[1].name}"] == "N"
    assert names[f"q.{axes[0].name}"] == "rad" and names[f"tau.{axes[0].name}"] == "N m"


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


def test_the_fmu_is_reproducible_and_its_guid_follows_the_controller(rig, tmp_path):
    files = render(rig.d)
    assert fmu_mod.package_fmu(rig.d, files) == rig.fmu.read_bytes()     # no timestamp, no temporary path
    other = syncgen.design(syncgen.load_spec(ROOT / "specs" / "paper4_sync.yaml"))
    assert fmu_mod.guid(other, render(other)) != rig.md.guid


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_the_wrapper_compiles_warning_free(rig, cc, tmp_path):
    if shutil.which(cc) is None:
        pytest.fail(f"{cc} is not installed: run the README's set-up command")
    src = rig.unzip / "sources"
    proc = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wconversion", "-Wshadow",
                           "-fPIC", "-shared", "-O2", f"-I{src}", str(src / f"{rig.spec.name}.c"),
                           str(src / f"{rig.spec.name}_fmu.c"), "-o", str(tmp_path / "x.so"), "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0 and not proc.stderr, proc.stderr


# --- closed loop -------------------------------------------------------------------------------

@pytest.mark.parametrize("spec_name", ["paper4_coupled_error", "paper4_coupled_control", "paper4_finite_time"])
def test_closed_loop_through_fmpy_equals_the_native_controller_bit_for_bit(spec_name, tmp_path):
    """Double and float alike: the FMU converts each double input to the real type as numpy does
    (round to nearest) and each result back exactly, and both binaries are compiled with the same
    flags (no contraction), so even a float spec matches bit for bit."""
    b = build_fmu(ROOT / "specs" / f"{spec_name}.yaml", tmp_path)
    ref, k, n_comm = reference(b.spec), 7, 120
    s = slave(b)
    got = run_fmu(b, s, ref, k, n_comm, lost_at=(60, 0))
    assert s.getReal([refs(b)["steps"]]) == [float(k * n_comm)]
    s.terminate()
    s.freeInstance()
    assert_bitwise(got, run_native(b, ref, k, n_comm, lost_at=(60, 0)))
    assert any(np.any(tau != 0) for _, tau in got)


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

def test_instantiate_reset_terminate_and_free_repeatedly(rig):
    ref, k, n = reference(rig.spec), 4, 25
    expected = run_native(rig, ref, k, n)
    for _ in range(3):
        s = slave(rig)
        for _ in range(3):
            assert_bitwise(run_fmu(rig, s, ref, k, n), expected)
            s.terminate()
            with pytest.raises(FMICallException):       # no step after terminate
                s.doStep(currentCommunicationPoint=n * k * rig.spec.sample_time,
                         communicationStepSize=k * rig.spec.sample_time)
            s.reset()
            assert s.getReal([refs(rig)["steps"]] + axis_vrs(rig, "tau")) == [0.0] * (1 + rig.spec.n)
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            s.exitInitializationMode()
        s.terminate()
        s.freeInstance()


def test_two_instances_interleaved_give_the_same_torques_as_each_alone(rig):
    k, n = 3, 40
    refs_ = (reference(rig.spec), reference(rig.spec, offset=0.3))
    alone = [run_native(rig, r, k, n) for r in refs_]
    a, b = slave(rig, "a"), slave(rig, "b")            # one shared library, two instances
    h = k * rig.spec.sample_time
    plants = [Plant(rig.spec), Plant(rig.spec)]
    vrs = [axis_vrs(rig, kind) for kind in ("q", "dq", "ref", "dref")]
    got = ([], [])
    for i in range(n):
        for j in ((0, 1) if i % 2 else (1, 0)):          # alternate which goes first
            s, p = (a, b)[j], plants[j]
            s.setReal(sum(vrs, []), list(p.q) + list(p.v) + list(refs_[j]) + [0.0] * rig.spec.n)
            s.doStep(currentCommunicationPoint=i * h, communicationStepSize=h)
            tau = np.array(s.getReal(axis_vrs(rig, "tau")))
            got[j].append((s.getInteger([refs(rig)["status"]])[0], tau))
            p.hold(tau, h)
    for j in range(2):
        assert_bitwise(got[j], alone[j])
    a.freeInstance()
    b.freeInstance()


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


def test_the_c_api_under_valgrind_two_instances_no_leak_no_error(rig, tmp_path):
    """Straight C, no FMPy: instantiate two instances, step them, a refused step, reset, terminate,
    free, three times; memcheck finds no error and no leak (the memory is the callbacks')."""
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
