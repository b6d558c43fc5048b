"""Hostile specs against the spec stage: each test is a class of attack or slip, probed with many
cases, not one. Messages are escaped and short; only regular files are read; a null value is an
absent key for every optional key of the schema; every number that reaches a generated file is
finite, normal and within its C type; names cannot shadow system headers or CMake targets; unit
slips get a hint; axes and task coordinates carry their units.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
import re
import sys
import threading
from pathlib import Path

import pytest
import yaml

from syncgen.errors import SpecError, escape
from syncgen.spec import loads, load
from syncgen.spec.model import TaskCoordinate
from syncgen.spec.names import CMAKE_TARGETS, C_HEADERS, POSIX_HEADERS, reserved_name
from syncgen.spec.schema import SCHEMA
from syncgen.spec.yamlload import load_yaml

from conftest import ROOT
from test_bad_specs import BASE, run_cli

SPECS = ROOT / "specs"
CONTROL = re.compile(r"[\x00-\x09\x0b-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069]")


def refused(text: str) -> SpecError:
    with pytest.raises(SpecError) as err:
        loads(text)
    return err.value


def dump(tree) -> str:
    return yaml.safe_dump(tree, sort_keys=False, allow_unicode=True, width=10 ** 6)


# --- 1. terminal control sequences ------------------------------------------------------------------

OSC = "\x1b]0;pwned\x07\rsyncgen: ok"            # a title sequence, then the line overwritten

HOSTILE_TEXT = {
    "key_top": BASE + '"\\e]0;pwned\\a\\rsyncgen: ok": 1\n',
    "key_nested": BASE.replace("law: {type: linear, K: 6.5}", 'law: {type: linear, K: 6.5, "\\e[2J\\e[H": 1}'),
    "key_in_list": BASE.replace("{name: q1, inertia: 1.0e-3}", '{name: q1, inertia: 1.0e-3, "\\u202eevil\\r": 1}'),
    "duplicate_key": BASE + '"\\e[31m": 1\n"\\e[31m": 2\n',
    "value_name": BASE.replace("name: rig4", 'name: "\\e]0;x\\a\\r\\n"'),
    "value_choice": BASE.replace("sample_time:", 'real: "\\e[5mfloat\\x9b"\nsample_time:'),
    "value_domain_key": BASE.replace("mode: coupled_error, matrix: hadamard, alpha: 0.8", "mode: task")
    .replace("control:", 'task: {h: [q1, q2, q3, q4], domain: {"\\e]0;t\\a": [0, 1]}}\ncontrol:'),
    "tag": BASE + 'x: !<tag:%1b]0;t%07%0d> 1\n',
    "line_separator_key": BASE + '"a\\Lb\\Pc\\x85": 1\n',
}


@pytest.mark.parametrize("case", list(HOSTILE_TEXT))
def test_spec_text_is_escaped_in_every_message(case):
    err = refused(HOSTILE_TEXT[case])
    for part in (str(err), err.path, err.message, json.dumps(err.as_dict(), ensure_ascii=False)):
        assert not CONTROL.search(part), f"raw control character in {part!r}"
    assert "\\x1b" in str(err) or "\\u202e" in str(err) or "\\u2028" in str(err) or "\\x85" in str(err), str(err)


def test_cli_message_and_file_name_are_escaped(tmp_path):
    spec = tmp_path / f"a{OSC}.yaml"
    spec.write_text(HOSTILE_TEXT["key_top"])
    for args in (("build", str(spec)), ("verify", "--json", str(spec))):
        r = run_cli(*args, out=tmp_path / "out" if args[0] == "build" else None)
        assert r.returncode == 2, r.stderr
        out = r.stderr if args[0] == "build" else r.stdout
        assert out.endswith("\n") and out.count("\n") == 1, out
        assert not CONTROL.search(out[:-1]), repr(out)
        assert "\\x1b]0;pwned\\x07\\rsyncgen: ok" in (out if args[0] == "build" else json.loads(out)["path"])


def test_escape_keeps_printable_text_and_is_idempotent():
    assert escape("axes[2].inertia: été µm ²") == "axes[2].inertia: été µm ²"
    once = escape(OSC)
    assert once == "\\x1b]0;pwned\\x07\\rsyncgen: ok" and escape(once) == once
    assert escape("a\nb\tc\x00\u2028\U000e0041") == "a\\nb\\tc\\x00\\u2028\\U000e0041"


# --- 2. size of messages ----------------------------------------------------------------------------

BIG = "q1 + " * 80_000 + "q1"        # 400 kB

HUGE = {
    "task_expression": BASE.replace("mode: coupled_error, matrix: hadamard, alpha: 0.8", "mode: task")
    .replace("control:", f'task: {{h: ["{BIG}", q2, q3, q4], domain: {{q1: [0, 1], q2: [0, 1], q3: [0, 1], '
                         f'q4: [0, 1]}}}}\ncontrol:'),
    "unknown_key": BASE + f'"{BIG}": 1\n',
    "name": BASE.replace("name: rig4", f'name: "{BIG}"'),
    "number_as_text": BASE.replace("sample_time: 1.0e-4", f'sample_time: "{BIG}"'),
    "choice": BASE.replace("sample_time:", f'real: "{BIG}"\nsample_time:'),
    "duplicate_key": BASE + f'"{BIG}": 1\n"{BIG}": 2\n',
    "description": BASE.replace("name: rig4", f'name: rig4\ndescription: "{BIG}"'),
    "unit": BASE.replace("mode: coupled_error, matrix: hadamard, alpha: 0.8", "mode: task")
    .replace("control:", f'task: {{matrix: [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]], coordinates: '
                         f'[{{name: x, unit: "{BIG}"}}, y, z, w]}}\ncontrol:'),
}


@pytest.mark.parametrize("case", list(HUGE))
def test_messages_quote_only_an_excerpt(case):
    err = refused(HUGE[case])
    assert len(str(err)) < 1500, f"{len(str(err))} characters: {str(err)[:300]}..."
    assert len(json.dumps(err.as_dict())) < 2000


# --- 3. only regular files --------------------------------------------------------------------------

def _load_with_timeout(path: Path, seconds: float = 10) -> SpecError:
    box: list = []
    t = threading.Thread(target=lambda: box.append(_catch(path)), daemon=True)
    t.start()
    t.join(seconds)
    if t.is_alive():          # unblock the reader before failing, so the test run does not hang
        fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK) if path.is_fifo() else None
        if fd is not None:
            os.close(fd)
        pytest.fail(f"load({path}) blocked for {seconds} s")
    return box[0]


def _catch(path: Path):
    try:
        load(path)
    except SpecError as exc:
        return exc
    return None


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "spec.yaml"
    os.mkfifo(fifo)
    err = _load_with_timeout(fifo)
    assert err is not None and "FIFO" in err.message and "not a regular file" in err.message
    r = run_cli("build", str(fifo), out=tmp_path / "out", timeout=30)
    assert r.returncode == 2 and "not a regular file" in r.stderr and r.written == [], r.stderr
    assert r.stderr.startswith(f"syncgen: error: {fifo}: "), r.stderr


@pytest.mark.parametrize("path, what", [("/dev/null", "character device"), ("/dev/zero", "character device"),
                                        ("/dev/tty", "character device"), ("/", "folder")])
def test_non_regular_files_are_refused(path, what):
    if not Path(path).exists():
        pytest.skip(f"no {path}")
    err = _load_with_timeout(Path(path))
    assert err is not None and what in err.message, err


def test_symlink_to_a_regular_file_is_read(tmp_path):
    spec = tmp_path / "real.yaml"
    spec.write_text(BASE)
    link = tmp_path / "link.yaml"
    link.symlink_to(spec)
    assert load(link).name == "rig4"


# --- 4. null is absent, for every optional key of the schema ----------------------------------------

def optional_keys(schema: dict, path: tuple = ()):
    """(parent path, key) of every optional key in the schema; '*' stands for a list's entries."""
    required = set(schema.get("required", ()))
    for key, sub in schema.get("properties", {}).items():
        if key not in required:
            yield path, key
        yield from optional_keys(sub, path + (key,))
    for branch in schema.get("oneOf", []) + schema.get("anyOf", []):
        yield from optional_keys(branch, path)
    if isinstance(schema.get("items"), dict):
        yield from optional_keys(schema["items"], path + ("*",))
    if isinstance(schema.get("additionalProperties"), dict):
        yield from optional_keys(schema["additionalProperties"], path + ("?",))


OPTIONAL = sorted(set(optional_keys(SCHEMA)))


def _bases() -> dict[str, dict]:
    bases = {p.stem: load_yaml(p.read_bytes())[0] for p in sorted(SPECS.glob("*.yaml"))}
    arm = copy.deepcopy(bases["arm2_circle"])        # the keys no example spec has
    arm["task"]["coordinates"] = [{"name": "x", "unit": "m"}, {"name": "y", "unit": "m"}]
    arm["axes"][0]["motion"] = "rotary"
    arm["sensors"] = {"counts_per_rev": 4096, "gear": [10, 5], "counter_bits": [16, 32], "direction": [1, -1],
                      "estimator": {"type": "pll", "bandwidth": [3000, 2000]}}
    arm["simulation"]["events"] = [{"at": 1.0, "axis": 0, "tracking": "lost"}]
    arm["simulation"]["plant"]["step_disturbance"] = {"at": 1, "torque": 0.1}
    bases["augmented"] = arm
    cc = copy.deepcopy(bases["paper4_coupled_control"])
    cc["control"]["sync"] = {"C": 100, "law": {"type": "sliding", "U": 10, "boundary_layer": 0.1},
                             "observer_gain": 2500}
    cc["simulation"]["uncertainty"] = {k: [0.5, 1.5] for k in ("inertia_scale", "viscous", "coulomb",
                                                              "coupling_stiffness", "load", "step_torque")}
    cc["simulation"]["uncertainty"]["seed"] = 3
    cc["sensors"] = {"counts_per_unit": 14016, "counter_bits": 16, "direction": -1,
                     "estimator": {"type": "observer", "bandwidth": 4000}}
    for axis in cc["axes"]:                # the ripple and saturation limits are fractions of it
        axis["torque_limit"] = 5
    cc["acceptance"].update(torque_ripple_max=0.2, saturation_max=0.05, velocity_error_max=0.5)
    bases["augmented_cc"] = cc
    cc["sweep"] = {"gains": {k: [0.5, 2] for k in ("control.C", "control.law.K", "control.observer_gain",
                                                   "control.sync.C", "control.sync.law.U",
                                                   "control.sync.observer_gain", "coupling.lambda",
                                                   "disturbance_observer.gain")},
                   "map": ["control.law.K", "control.sync.C"], "grid": 4}
    ce = copy.deepcopy(bases["paper4_coupled_error"])         # the sweep section's keys
    ce["sweep"] = {"gains": {"control.law.K": [0.5, 2], "coupling.alpha": [0.5, 1]},
                   "map": ["control.law.K", "coupling.alpha"], "grid": 4}
    bases["augmented_sweep"] = ce
    return bases


BASES = _bases()


def _parents(tree, path: tuple):
    """The mappings at `path` in tree ('*': the first entry of a list, '?': the first value)."""
    node = tree
    for part in path:
        if part == "*":
            if not isinstance(node, list) or not node:
                return None
            node = node[0]
        elif part == "?":
            if not isinstance(node, dict) or not node:
                return None
            node = next(iter(node.values()))
        else:
            if not isinstance(node, dict) or part not in node:
                return None
            node = node[part]
    return node if isinstance(node, dict) else None


def _outcome(tree):
    try:
        spec = loads(dump(tree))
    except SpecError as exc:
        return ("refused", exc.path, exc.message)
    return dataclasses.replace(spec, sha256="", lines=())


@pytest.mark.parametrize("parent, key", OPTIONAL, ids=[".".join(p + (k,)) for p, k in OPTIONAL])
def test_null_is_the_same_as_absent(parent, key):
    tried = 0
    for name, base in BASES.items():
        with_null = copy.deepcopy(base)
        node = _parents(with_null, parent)
        if node is None:
            continue
        node[key] = None
        without = copy.deepcopy(base)
        _parents(without, parent).pop(key, None)
        assert _outcome(with_null) == _outcome(without), f"{name}: {'.'.join(parent + (key,))}: ~"
        tried += 1
    assert tried, f"no base spec has {'.'.join(parent)}: add one to _bases() so the key is tested"


@pytest.mark.parametrize("text", ["real: ~", "real: null", "real:"])
def test_reported_nulls_take_the_default(text):
    spec = loads(BASE.replace("sample_time:", f"{text}\nsample_time:").replace(
        "duration: 1", "duration: ~\n  record_interval: ~\n  plant: {viscous: ~}\n  sensors: ~").replace(
        "simulation:", "sensors: {counts_per_rev: 2048, gear: ~, counts_per_unit: ~, counter_bits: ~, direction: ~,\n"
        "          estimator: {type: difference, bandwidth: 2000}}\nsimulation:"))
    assert spec.real == "double" and spec.simulation.duration == 5.0
    assert spec.simulation.plant.viscous == (0.0,) * 4
    assert spec.sensors.counter_bits == (32,) * 4 and spec.sensors.direction == (1,) * 4
    assert spec.sensors.counts_per_unit == (2048 / (2 * math.pi),) * 4
    assert spec.simulation.record_interval == pytest.approx(1e-3)


def test_a_required_key_with_null_is_missing():
    assert refused(BASE.replace("sample_time: 1.0e-4", "sample_time: ~")).message == "is required"


# --- 5. numbers that reach generated files ----------------------------------------------------------

LONG_MAX = 2 ** 31 - 1        # the C long of <name>_sim.c, at its narrowest
FLT_MAX = 3.4028234663852886e38


def generated_numbers(spec) -> dict[str, float]:
    """The numbers codegen writes into the generated files (codegen._context), computed as it does."""
    ts, sim = spec.sample_time, spec.simulation
    plant = sim.plant
    out = {"ts": ts, "steps": round(sim.duration / ts), "record_every": max(1, round(sim.record_interval / ts)),
           "spring": plant.coupling_stiffness, "frequency": sim.reference.frequency,
           "step_at": plant.step_disturbance.at if plant.step_disturbance else -1.0}
    if spec.sensors is not None:          # the encoder's and the estimator's constants (estimator.py)
        for k, (counts, bw) in enumerate(zip(spec.sensors.counts_per_unit, spec.sensors.bandwidth)):
            out[f"counts[{k}]"], out[f"count[{k}]"] = counts, spec.sensors.count(k)
            out[f"filter[{k}]"] = -math.expm1(-bw * ts)
            out[f"pll_kp[{k}]"], out[f"pll_ki[{k}]"], out[f"ts_ki[{k}]"] = 2 * bw, bw * bw, ts * bw * bw
    for k, ax in enumerate(spec.axes):
        out[f"inertia[{k}]"] = ax.inertia * plant.inertia_scale[k]
        out[f"1/inertia[{k}]"] = 1.0 / (ax.inertia * plant.inertia_scale[k])
        for field in ("viscous", "coulomb", "load"):
            out[f"{field}[{k}]"] = getattr(plant, field)[k]
        out[f"ref[{k}]"] = sim.reference.value[k]
    for i, ev in enumerate(sim.events):
        out[f"event[{i}]"] = math.ceil(ev.at / ts - 1e-9)
    return out


def _check_generated(spec):
    for key, x in generated_numbers(spec).items():
        assert math.isfinite(x), f"{key} = {x}"
        assert x == 0 or abs(x) >= sys.float_info.min, f"{key} = {x} is subnormal"
        if key in ("steps", "record_every") or key.startswith("event"):
            assert 0 <= x <= LONG_MAX, f"{key} = {x}"
    if spec.real == "float":
        for x in (spec.sample_time, *(ax.inertia for ax in spec.axes)):
            assert abs(x) <= FLT_MAX


@pytest.mark.parametrize("change, path", [
    ("duration: 1\n  record_interval: 1.0e+20", "simulation.record_interval"),
    ("duration: 1\n  record_interval: 1.0e+308", "simulation.record_interval"),
    ("duration: 1\n  record_interval: 1.0e+309", "simulation.record_interval"),
    ("duration: 1\n  plant: {inertia_scale: 1.0e300}", "simulation.plant.inertia_scale"),
    ("duration: 1\n  plant: {inertia_scale: [1.0e-320, 0.9, 1, 1]}", "simulation.plant.inertia_scale[0]"),
    ("duration: 1\n  plant: {inertia_scale: [5.0e-324, 0.9, 1, 1]}", "simulation.plant.inertia_scale[0]"),
    ("duration: 1\n  plant: {inertia_scale: [1, 1.0e-10, 1, 1]}", "simulation.plant.inertia_scale[1]"),
    ("duration: 1\n  uncertainty: {inertia_scale: [1.0e-320, 0.9]}", "simulation.uncertainty.inertia_scale[0]"),
    ("duration: 1\n  uncertainty: {inertia_scale: [0.5, 1.0e+20]}", "simulation.uncertainty.inertia_scale[1]"),
    ("duration: 1.0e-6", "simulation.duration"),
    ("duration: 1\n  plant: {viscous: 1.0e-310}", "simulation.plant.viscous"),
    ("duration: 1\n  plant: {step_disturbance: {at: 1.0e-320, torque: 1}}", "simulation.plant.step_disturbance.at"),
    ("sensors: {counts_per_unit: 1000, estimator: {type: difference, bandwidth: 1.0e-300}}",
     "sensors.estimator.bandwidth"),
    ("sensors: {counts_per_unit: 1.0e+300, estimator: {type: pll, bandwidth: 100}}", "sensors.counts_per_unit"),
    ("sensors: {counts_per_rev: 1.0e+10, gear: 1.0e+5, estimator: {type: pll, bandwidth: 100}}",
     "sensors.counts_per_rev"),
    ("sensors: {counts_per_rev: 1000, gear: 1.0e-320, estimator: {type: pll, bandwidth: 100}}", "sensors.gear"),
    ("reference: {type: constant, value: [1, 2, 3, 4]}", "simulation.reference.frequency"),
])
def test_numbers_reaching_generated_files_are_checked(change, path):
    text = BASE.replace("acceptance: {settling_time_max: 1.5}", "")
    if change.startswith("reference"):
        text = text.replace(change, "reference: {type: sine, amplitude: 1, frequency: 1.0e-320}")
    elif change.startswith("sensors"):
        text = text.replace("simulation:", f"{change}\nsimulation:")
    else:
        text = text.replace("duration: 1", change)
    err = refused(text)
    assert err.path == path and err.line is not None, str(err)


def test_huge_inertia_times_scale_is_refused():
    err = refused(BASE.replace("{name: q1, inertia: 1.0e-3}", "{name: q1, inertia: 1.0e12}")
                  .replace("duration: 1", "duration: 1\n  plant: {inertia_scale: [10, 1, 1, 1]}"))
    assert err.path == "simulation.plant.inertia_scale[0]" and "true inertia" in err.message


def _numeric_leaves(tree, path=()):
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _numeric_leaves(v, path + (k,))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            yield from _numeric_leaves(v, path + (i,))
    elif isinstance(tree, (int, float)) and not isinstance(tree, bool):
        yield path


def _set(tree, path, value):
    node = tree
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value


@pytest.mark.parametrize("base", ["paper4_coupled_error", "augmented", "augmented_cc", "paper4_sliding"])
def test_every_number_is_normal_or_refused(base):
    """Every number of the format, set to a subnormal, is refused; set to the extremes of a double, it
    is refused or gives generated numbers that are finite, normal and within their C types."""
    tree = BASES[base]
    for leaf in _numeric_leaves(tree):
        for value in (5e-324, 1e-310):
            bad = copy.deepcopy(tree)
            _set(bad, leaf, value)
            with pytest.raises(SpecError):
                loads(dump(bad))
        for value in (1e308, -1e308, 1e-300, 1e300, 2.0 ** 62, 1e-20):
            bad = copy.deepcopy(tree)
            _set(bad, leaf, value)
            try:
                spec = loads(dump(bad))
            except SpecError:
                continue
            _check_generated(spec)


# --- 6. names that break what they generate ---------------------------------------------------------

@pytest.mark.parametrize("name", ["stdio", "stdlib", "string", "math", "Stdio", "STDINT", "time", "float_",
                                  "unistd", "pthread", "arm_math", "cmsis_gcc", "cmsis_anything", "core_cm4",
                                  "stm32f4xx_hal", "FreeRTOS", "all", "ALL", "clean", "help", "install", "test",
                                  "package", "package_source", "edit_cache", "rebuild_cache", "depend",
                                  "ALL_BUILD", "zero_check", "RUN_TESTS", "INSTALL", "PACKAGE", "Nightly",
                                  "cmake_force", "assert", "errno", "signal", "threads", "complex"])
def test_names_that_shadow_headers_or_cmake_targets_are_refused(name):
    if name == "float_":
        assert reserved_name(name) is None            # a near miss is fine
        return
    err = refused(BASE.replace("name: rig4", f"name: {name}"))
    assert err.path == "name" and err.line == 2, str(err)
    assert "header" in err.message or "CMake" in err.message, err.message


@pytest.mark.parametrize("name", ["rig4", "gantry", "sample", "mkctl", "testbench", "installer", "alloc8",
                                  "stdio2", "my_math", "paper4", "nrfx", "sample3"])
def test_ordinary_names_are_kept(name):
    assert loads(BASE.replace("name: rig4", f"name: {name}")).name == name


def test_the_name_lists_cover_the_standards():
    for header in ("stdio", "stdint", "stdatomic", "threads", "uchar", "tgmath", "stdbit"):
        assert header in C_HEADERS
    for header in ("unistd", "pthread", "fcntl", "termios"):
        assert header in POSIX_HEADERS
    for target in ("all", "clean", "help", "install", "test", "package", "package_source", "edit_cache",
                   "rebuild_cache", "depend", "all_build", "zero_check", "run_tests"):
        assert target in CMAKE_TARGETS


# --- 7. unit hints ----------------------------------------------------------------------------------

@pytest.mark.parametrize("change, path, hint", [
    (("sample_time: 1.0e-4", "sample_time: 125"), "sample_time", "did you mean 125e-6 (125 us)"),
    (("sample_time: 1.0e-4", "sample_time: 28.5"), "sample_time", "did you mean 28.5e-6"),
    (("duration: 1", "duration: 5000"), "simulation.duration", "did you mean 5000e-3 (5000 ms)"),
    (("duration: 1", "duration: 2\n  record_interval: 100"), "simulation.record_interval", "did you mean 100e-3"),
    (("duration: 1", "duration: 5\n  events: [{at: 2510, axis: 0, tracking: lost}]"), "simulation.events[0].at",
     "did you mean 2510e-3"),
    (("law: {type: linear, K: 6.5}", "law: {type: finite_time, K: 6.5, rho: 50}"), "control.law.rho",
     "did you mean 0.5"),
    (("reference: {type: constant, value: [1, 2, 3, 4]}", "reference: {type: sine, amplitude: 1, frequency: 31400}"),
     "simulation.reference.frequency", "if 31400 is in rad/s, write 4997"),
])
def test_unit_slips_get_a_hint(change, path, hint):
    err = refused(BASE.replace(*change).replace("acceptance: {settling_time_max: 1.5}", ""))
    assert err.path == path and hint in err.message, str(err)


@pytest.mark.parametrize("change", [("sample_time: 1.0e-4", "sample_time: -1"),
                                    ("duration: 1", "duration: 1\n  events: [{at: 1.5, axis: 0, tracking: lost}]"),
                                    ("law: {type: linear, K: 6.5}", "law: {type: finite_time, K: 6.5, rho: 1}")])
def test_no_hint_where_the_intent_is_not_obvious(change):
    assert "did you mean" not in refused(BASE.replace(*change)).message


# --- 8. units per axis and task coordinates ---------------------------------------------------------

def test_axis_motion_is_read():
    spec = loads(BASE.replace("{name: q2, inertia: 1.0e-3}", "{name: q2, inertia: 1.0e-3, motion: linear}"))
    assert [ax.motion for ax in spec.axes] == ["rotary", "linear", "rotary", "rotary"]
    assert spec.axes[1].position_unit == "m" and spec.axes[0].effort_unit == "N m"


@pytest.mark.parametrize("value", ["prismatic", "Linear", 1, "[linear]"])
def test_axis_motion_is_checked(value):
    err = refused(BASE.replace("{name: q2, inertia: 1.0e-3}", f"{{name: q2, inertia: 1.0e-3, motion: {value}}}"))
    assert err.path == "axes[1].motion" and "rotary, linear" in err.message


TASK = BASE.replace("mode: coupled_error, matrix: hadamard, alpha: 0.8", "mode: task").replace(
    "control:", "task:\n  matrix: [[1, 1, 0, 0], [1, -1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n  COORDS\ncontrol:")


def test_task_coordinates_are_read():
    spec = loads(TASK.replace("COORDS", "coordinates: [{name: x, unit: m}, {name: y, unit: \"m/s^2\"}, z, "
                                        "{name: phi}]"))
    assert spec.task.coordinates == (TaskCoordinate("x", "m"), TaskCoordinate("y", "m/s^2"),
                                     TaskCoordinate("z", ""), TaskCoordinate("phi", ""))
    assert loads(TASK.replace("COORDS", "coordinates: ~")).task.coordinates == ()


@pytest.mark.parametrize("coords, path, text", [
    ("[x, y, z]", "task.coordinates", "must be a list of 4 coordinates"),
    ("[x, y, z, w, v]", "task.coordinates", "must be a list of 4 coordinates"),
    ("{x: m}", "task.coordinates", "must be a list"),
    ("[x, y, x, w]", "task.coordinates[2]", "already the name"),
    ("[x, 1y, z, w]", "task.coordinates[1]", "C identifier"),
    ("[x, int, z, w]", "task.coordinates[1]", "C keyword"),
    ("[x, {name: y, unit: \"12345678901234567\"}, z, w]", "task.coordinates[1].unit", "at most 16"),
    ("[x, {name: y, unit: \"m */ evil\"}, z, w]", "task.coordinates[1].unit", "must not contain"),
    ("[x, {name: y, unit: \"m\\e[2J\"}, z, w]", "task.coordinates[1].unit", "may hold only"),
    ("[x, {name: y, unit: \"m,s\"}, z, w]", "task.coordinates[1].unit", "may hold only"),
    ("[x, {name: y, unit: [m]}, z, w]", "task.coordinates[1].unit", "must be text"),
    ("[x, {name: y, units: m}, z, w]", "task.coordinates[1].units", "did you mean 'unit'"),
    ("[x, {unit: m}, z, w]", "task.coordinates[1].name", "is required"),
])
def test_task_coordinates_are_checked(coords, path, text):
    err = refused(TASK.replace("COORDS", f"coordinates: {coords}"))
    assert err.path == path and text in err.message, str(err)


def test_coordinates_only_in_the_task_section():
    err = refused(BASE.replace("control:", "task: {coordinates: [x, y, z, w]}\ncontrol:"))
    assert err.path == "task"
