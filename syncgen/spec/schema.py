"""JSON Schema (draft 2020-12) of spec format v1, for editors' completion and checking.

The loader (loader.py) is the authority: it checks everything here and the semantics the schema
cannot say (matrix dimensions against the number of axes, regularity, keys per mode).
"""

from __future__ import annotations

from .dynamics import SCHEMA as DYNAMICS_SCHEMA

POSITIVE = {"type": "number", "exclusiveMinimum": 0}
NONNEGATIVE = {"type": "number", "minimum": 0}
NUMBER = {"type": "number"}
POSITION = {"type": "number", "minimum": -1e12, "maximum": 1e12}     # scenario.POSITION


def _per_axis(item: dict, what: str) -> dict:
    return {"description": f"{what}: a scalar (every axis) or one value per axis",
            "oneOf": [item, {"type": "array", "items": item, "minItems": 1, "maxItems": 256}]}


# every gain a `sweep.gains` key may name (gains.gain_keys says which a given spec has)
GAIN_KEYS = ("disturbance_observer.gain", "control.C", "control.law.K", "control.law.U", "control.observer_gain",
             "control.sync.C", "control.sync.law.K", "control.sync.law.U", "control.sync.observer_gain",
             "coupling.alpha", "coupling.lambda", "sensors.estimator.bandwidth")

IDENT = {"type": "string", "pattern": "^[A-Za-z][A-Za-z0-9_]*$", "maxLength": 31}

LAW = {
    "type": "object",
    "required": ["type"],
    "oneOf": [
        {"properties": {"type": {"const": "linear"}, "K": _per_axis(POSITIVE, "K, 1/s")},
         "required": ["K"], "additionalProperties": False},
        {"properties": {"type": {"const": "sliding"}, "U": _per_axis(POSITIVE, "U, rad/s^2"),
                        "boundary_layer": _per_axis(POSITIVE, "phi, rad/s"),
                        "discretization": {"enum": ["explicit", "implicit"], "default": "explicit",
                                           "description": "implicit: Psi in U sgn(sigma[k+1]), no numerical "
                                                          "chattering"},
                        "compensation": {"enum": ["observer", "one_sample"], "default": "observer",
                                         "description": "implicit only: the residual of the equivalent control "
                                                        "by the loop's observer (lag 1/L, sliding band O(Ts)) or "
                                                        "as last sample's (deadbeat, band O(Ts^2))"}},
         "required": ["U"], "additionalProperties": False},
        {"properties": {"type": {"const": "finite_time"}, "K": _per_axis(POSITIVE, "K"),
                        "rho": {"type": "number", "exclusiveMinimum": 0, "exclusiveMaximum": 1},
                        "boundary_layer": _per_axis(POSITIVE, "phi, rad/s"),
                        "discretization": {"enum": ["explicit"], "default": "explicit",
                                           "description": "the implicit finite-time law is not implemented"}},
         "required": ["K", "rho"], "additionalProperties": False},
    ],
}

LOOP_PROPS = {
    "C": _per_axis(POSITIVE, "generalized error gain C, 1/s"),
    "law": LAW,
    "observer_gain": _per_axis(POSITIVE, "equivalent-control observer gain L, 1/s"),
}

SENSORS = {
    "type": "object", "additionalProperties": False, "required": ["estimator"],
    "description": "encoder counts in, velocity estimated inside the controller",
    "oneOf": [{"required": ["counts_per_rev"]}, {"required": ["counts_per_unit"]}],
    "dependentRequired": {"gear": ["counts_per_rev"]},
    "properties": {
        "counts_per_rev": _per_axis(POSITIVE, "counts per motor revolution after x4 decoding (rotary axes)"),
        "gear": _per_axis({**POSITIVE, "default": 1}, "motor revolutions per axis revolution"),
        "counts_per_unit": _per_axis(POSITIVE, "counts per rad (rotary) or per m (linear), after any gear"),
        "counter_bits": _per_axis({"enum": [16, 32], "default": 32}, "width of the hardware counter, which wraps"),
        "direction": _per_axis({"enum": [1, -1], "default": 1}, "-1: the count falls as the position rises"),
        "estimator": {"type": "object", "required": ["type", "bandwidth"], "additionalProperties": False,
                      "properties": {"type": {"enum": ["observer", "pll", "difference"]},
                                     "bandwidth": _per_axis(POSITIVE, "rad/s")}}},
}

SUPERVISION = {
    "type": "object", "additionalProperties": False,
    "description": "the limits the generated step watches; a trip latches a fault (status 3, the safe output) "
                   "until <name>_clear_fault",
    "anyOf": [{"required": ["following_error"]}, {"required": ["sync_error"]}, {"required": ["count_jump"]}],
    "properties": {
        "following_error": _per_axis(POSITIVE, "|e_k| above it trips, rad (task modes: per task coordinate)"),
        "sync_error": {**POSITIVE, "description": "rad: max_k e_k - min_k e_k above it trips; not in the task "
                       "modes, at least two axes"},
        "count_jump": _per_axis({"type": "integer", "minimum": 1}, "counts in one sample above which the encoder "
                                "is implausible (needs sensors; below 2^(counter_bits - 1))"),
        "action": {"enum": ["brake", "zero_torque"], "default": "brake",
                   "description": "what the step outputs once tripped: brake, -sat(a_k brake_rate w_k), or zero"},
        "brake_rate": {**POSITIVE, "default": 20, "description": "1/s, action brake only: brake_rate x "
                       "sample_time <= 0.5, with sensors <= min(estimator.bandwidth) / 4"},
        "sync_effort": {"type": "object", "required": ["fraction", "time"], "additionalProperties": False,
                        "description": "warning flag (not a fault): the spread max_k tau_k/L_k - min_k tau_k/L_k "
                                       "above fraction for longer than time; needs a torque_limit on every axis",
                        "properties": {"fraction": {"type": "number", "exclusiveMinimum": 0, "exclusiveMaximum": 2},
                                       "time": {**POSITIVE, "description": "s, >= sample_time"}}}},
}

EVENT = {
    "type": "object", "required": ["at", "axis"], "additionalProperties": False,
    "description": "exactly one of tracking (the axis's controller switched off or on) and fault (the machine "
                   "breaks)",
    "oneOf": [{"required": ["tracking"], "not": {"required": ["fault"]}},
              {"required": ["fault"], "not": {"required": ["tracking"]}}],
    "properties": {
        "at": NONNEGATIVE, "axis": {"type": "integer", "minimum": 0},
        "tracking": {"enum": ["lost", "restored"]},
        "fault": {"enum": ["drive_lost", "encoder_frozen", "jam", "binding"],
                  "description": "drive_lost: no torque reaches the axis; encoder_frozen (needs sensors): its "
                                 "counter stops; jam: a friction that resists the motion; binding: a growing friction"},
        "torque": {**NUMBER, "not": {"const": 0},
                   "description": "jam: N m (linear: N) of friction from at on (its magnitude); binding: N m/s of friction growth "
                                  "(> 0); required for these two, refused otherwise"}},
}

SCHEMA: dict = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "syncgen spec, format 1",
    "type": "object",
    "required": ["syncgen", "name", "sample_time", "axes", "coupling", "control"],
    "additionalProperties": False,
    "properties": {
        "syncgen": {"const": 1, "description": "spec format version"},
        "name": {**IDENT, "description": "C identifier, prefix of every generated symbol"},
        "description": {"type": "string", "maxLength": 4000},
        "sample_time": {"type": "number", "exclusiveMinimum": 0, "maximum": 1, "description": "s"},
        "real": {"enum": ["double", "float"], "default": "double"},
        "axes": {"type": "array", "minItems": 1, "maxItems": 256, "items": {
            "type": "object", "required": ["name", "inertia"], "additionalProperties": False,
            "properties": {"name": IDENT, "inertia": {**POSITIVE, "description": "nominal a_k, kg m^2 (linear: kg)"},
                           "torque_limit": {**POSITIVE, "description": "N m (linear: N)"},
                           "motion": {"enum": ["rotary", "linear"], "default": "rotary",
                                      "description": "units of the axis: rad, N m (rotary) or m, N (linear)"}}}},
        "disturbance_observer": {"type": "object", "required": ["gain"], "additionalProperties": False,
                                 "properties": {"gain": _per_axis(POSITIVE, "DOB gain l, 1/s")}},
        "coupling": {"type": "object", "required": ["mode"], "additionalProperties": False, "properties": {
            "mode": {"enum": ["tracking", "sync", "coupled_error", "coupled_control", "task", "task_sync",
                              "task_coupled_error"]},
            "matrix": {"oneOf": [{"enum": ["hadamard", "common_difference"]},
                                 {"type": "array", "items": {"type": "array", "items": NUMBER}}]},
            "alpha": _per_axis(POSITIVE, "coupled-error weight"),
            "lambda": {**POSITIVE, "description": "coupled-control weight of the sync loop"},
            "formulation": {"enum": ["neutral_free", "paper"], "default": "neutral_free",
                            "description": "coupled_control: what the tracking observer is fed"}}},
        "task": {"type": "object", "additionalProperties": False,
                 "description": "task modes: h(q) as expressions (h) or h = matrix q",
                 "properties": {
                     "h": {"type": "array", "items": {"type": "string", "maxLength": 2000}},
                     "matrix": {"type": "array", "items": {"type": "array", "items": NUMBER}},
                     "constants": {"type": "object", "additionalProperties": NUMBER},
                     "domain": {"type": "object", "additionalProperties": {
                         "type": "array", "items": NUMBER, "minItems": 2, "maxItems": 2}},
                     "coordinates": {"type": "array", "maxItems": 6,
                                     "description": "name and unit of each task coordinate (labels only)",
                                     "items": {"oneOf": [IDENT, {
                                         "type": "object", "required": ["name"], "additionalProperties": False,
                                         "properties": {"name": IDENT,
                                                        "unit": {"type": "string", "maxLength": 16}}}]}}}},
        "control": {"type": "object", "required": ["C", "law", "observer_gain"], "additionalProperties": False,
                    "properties": {**LOOP_PROPS, "sync": {"type": "object", "additionalProperties": False,
                                                          "properties": LOOP_PROPS}}},
        "simulation": {"type": "object", "additionalProperties": False, "properties": {
            "duration": {"type": "number", "exclusiveMinimum": 0, "maximum": 600, "default": 5},
            "record_interval": POSITIVE,
            "initial_position": _per_axis(POSITION, "q(0), rad"),
            "uncertainty": {"type": "object", "additionalProperties": False, "properties": {
                **{k: {"type": "array", "items": NUMBER, "minItems": 2, "maxItems": 2}
                   for k in ("inertia_scale", "viscous", "coulomb", "coupling_stiffness", "load", "step_torque")},
                "seed": {"type": "integer", "minimum": 0}}},
            "plant": {"type": "object", "additionalProperties": False, "properties": {
                "dynamics": DYNAMICS_SCHEMA,
                "inertia_scale": _per_axis(POSITIVE, "true / nominal inertia"),
                "viscous": _per_axis(NONNEGATIVE, "N m s/rad"),
                "coulomb": _per_axis(NONNEGATIVE, "N m"),
                "coupling_stiffness": {**NONNEGATIVE, "description": "N m/rad, chain of neighbours"},
                "load": _per_axis(NUMBER, "N m"),
                "load_inertia": _per_axis(NONNEGATIVE, "compliant drive: the inertia behind the transmission, "
                                          "part of inertia x inertia_scale (0: rigid)"),
                "stiffness": _per_axis(NONNEGATIVE, "compliant drive: the transmission's stiffness, N m/rad, > 0 "
                                       "where load_inertia > 0"),
                "damping": _per_axis(NONNEGATIVE, "compliant drive: the transmission's damping, N m s/rad"),
                "encoder": {"description": "compliant drive: the side the measured position comes from: a scalar "
                            "(every axis) or one value per axis", "default": "motor",
                            "oneOf": [{"enum": ["motor", "load"]},
                                      {"type": "array", "items": {"enum": ["motor", "load"]}, "minItems": 1,
                                       "maxItems": 256}]},
                "step_disturbance": {"type": "object", "required": ["at", "torque"], "additionalProperties": False,
                                     "properties": {"at": NONNEGATIVE, "torque": _per_axis(NUMBER, "N m")}}}},
            "reference": {"oneOf": [
                {"type": "object", "required": ["type", "value"], "additionalProperties": False,
                 "properties": {"type": {"const": "constant"}, "value": _per_axis(POSITION, "rad")}},
                {"type": "object", "required": ["type", "amplitude", "frequency"], "additionalProperties": False,
                 "properties": {"type": {"const": "sine"}, "amplitude": _per_axis(POSITION, "rad"),
                                "frequency": {**POSITIVE, "description": "Hz"},
                                "offset": _per_axis(POSITION, "rad"), "phase": _per_axis(POSITION, "rad")}}]},
            "events": {"type": "array", "items": EVENT}}},
        "sensors": SENSORS,
        "supervision": SUPERVISION,
        "acceptance": {"type": "object", "additionalProperties": False, "properties": {
            **{k: POSITIVE for k in ("settling_time_max", "steady_state_error_max", "sync_error_max",
                                     "peak_error_max")},
            "torque_ripple_max": {**POSITIVE, "default": 0.1, "description": "sensors only: steady-state "
                                  "peak-to-peak torque over the last second, a fraction of the torque limit"},
            "saturation_max": {"type": "number", "minimum": 0, "maximum": 1, "default": 0.01,
                               "description": "fraction of the last second an axis sits on its torque limit"},
            "velocity_error_max": {**POSITIVE, "description": "sensors only: RMS error of the velocity "
                                   "estimate over the last second (default: one count / (Ts sqrt 6))"},
            "recovery_time_max": {**POSITIVE, "description": "s: the time after an event (the first of "
                                  "simulation.events; in coupled_control also each loss verify simulates) "
                                  "until the error stays within the band, measured before the next event or "
                                  "a later step disturbance; needs an event or mode coupled_control"},
            "trip_time_max": {**POSITIVE, "default": 0.005, "description": "supervision only: s from a fault "
                              "event to the supervisor's trip"},
            "rest_time_max": {**POSITIVE, "default": 0.5, "description": "supervision only: s from the trip "
                              "until every axis is at rest"},
            "sensitivity_peak_max": {**POSITIVE, "default": 2.0, "description": "every loop broken at the plant "
                                     "input: the peak of |S| = |1 / (1 + L)|"},
            "phase_margin_min": {**POSITIVE, "default": 45.0, "description": "every loop: phase margin, deg"},
            "gain_margin_min": {**POSITIVE, "default": 6.0, "description": "every loop: gain margin, dB, up "
                                "and down"},
            "delay_margin_min": {**POSITIVE, "default": 2.0, "description": "every loop: delay margin, "
                                 "samples"}}},
        "sweep": {"type": "object", "additionalProperties": False, "required": ["gains"],
                  "description": "gain ranges for verify --sweep N and the pass/fail map of verify --plot DIR",
                  "properties": {
                      "gains": {"type": "object", "minProperties": 1, "additionalProperties": False,
                                "description": "factors [low, high] on the spec's value of each gain",
                                "properties": {k: {"type": "array", "items": POSITIVE, "minItems": 2, "maxItems": 2}
                                               for k in GAIN_KEYS}},
                      "map": {"type": "array", "items": {"enum": list(GAIN_KEYS)}, "minItems": 2, "maxItems": 2,
                              "description": "the two gains (x, y) of the pass/fail map"},
                      "grid": {"type": "integer", "minimum": 2, "maximum": 32, "default": 8,
                               "description": "map cells per side"}}},
    },
}
