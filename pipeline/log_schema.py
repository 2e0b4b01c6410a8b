"""The MCAP log of one bed (DESIGN.md Sec. 5, a contract): topics, message schemas, versions.

| topic           | encoding                 | one message holds                                   |
| /run            | json (jsonschema)        | scene, protocol, seed, program and format version   |
| /events/contact | protobuf ContactEvents   | a batch of contact events, packed columns           |
| /events/support | protobuf SupportEvents   | a batch of support changes, packed columns          |
| /taps           | json (jsonschema)        | tap started / settled (digest) / unsettled          |
| /frames         | protobuf Frame           | positions, angles, velocities, spins of every disk  |
| /checkpoint     | protobuf Checkpoint      | everything needed to continue the bed bit for bit   |

log_time is the simulation time since the start of the bed in nanoseconds, the time unit
sqrt(d/g) counting as one second. Bulk batches are protobuf with packed fixed-width fields
(pipeline/protobuf.py; `arches bench --only log` measures the cost), small messages JSON.
A reader refuses a log whose format version is newer than FORMAT_VERSION.
"""
from __future__ import annotations

import json
from importlib import metadata

from pipeline.protobuf import Field, MessageType, file_descriptor_set

FORMAT = "arches-log"
FORMAT_VERSION = 1
PACKAGE = "arches.v1"

RUN, CONTACT, SUPPORT, TAPS, FRAMES, CHECKPOINT = (
    "/run", "/events/contact", "/events/support", "/taps", "/frames", "/checkpoint")
TOPICS = (RUN, CONTACT, SUPPORT, TAPS, FRAMES, CHECKPOINT)


def _fields(*spec) -> tuple[Field, ...]:
    out = []
    for number, item in enumerate(spec, start=1):
        name, kind = item[:2]
        out.append(Field(name, number, kind, repeated=len(item) < 3))
    return tuple(out)


CONTACT_EVENTS = MessageType("ContactEvents", _fields(
    ("step", "sfixed64"), ("kind", "sfixed32"), ("i", "sfixed32"), ("j", "sfixed32")))
SUPPORT_EVENTS = MessageType("SupportEvents", _fields(
    ("step", "sfixed64"), ("i", "sfixed32"), ("side", "sfixed32"), ("old_value", "sfixed32"),
    ("new_value", "sfixed32")))
FRAME = MessageType("Frame", _fields(
    ("tap", "sfixed64", "scalar"), ("step", "sfixed64", "scalar"), ("time", "double", "scalar"),
    ("box_y", "double", "scalar"), ("x", "double"), ("y", "double"), ("angle", "double"),
    ("vx", "double"), ("vy", "double"), ("omega", "double")))
# The arrays of sim.Simulation.checkpoint(), flattened, plus where the bed stood.
CHECKPOINT_ARRAYS = (
    ("positions", "double"), ("velocities", "double"), ("spins", "double"), ("angles", "double"),
    ("forces", "double"), ("torques", "double"), ("n_left", "sfixed64"), ("n_right", "sfixed64"),
    ("pair_i", "sfixed64"), ("pair_j", "sfixed64"), ("pair_zeta", "double"), ("wall_zeta", "double"),
    ("wall_touch", "sfixed64"), ("clock", "double"), ("counters", "sfixed64"), ("motion", "double"))
CHECKPOINT_MSG = MessageType("Checkpoint", _fields(
    ("tap", "sfixed64", "scalar"), ("step", "sfixed64", "scalar"), *CHECKPOINT_ARRAYS))

PROTO_MESSAGES = {CONTACT: CONTACT_EVENTS, SUPPORT: SUPPORT_EVENTS, FRAMES: FRAME, CHECKPOINT: CHECKPOINT_MSG}
DESCRIPTORS = file_descriptor_set(PACKAGE, "arches/v1/log.proto", PROTO_MESSAGES.values())

RUN_SCHEMA = {
    "$schema": "http://json-schema.org/draft-07/schema#",
    "title": "arches run",
    "type": "object",
    "required": ["format", "format_version", "program_version", "scene", "protocol", "seed", "units"],
    "properties": {
        "format": {"const": FORMAT},
        "format_version": {"type": "integer"},
        "program_version": {"type": "string"},
        "scene": {"type": "object"},
        "protocol": {"type": "object"},
        "seed": {"type": "integer"},
        "bed": {"type": "integer"},
        "kind": {"enum": ["annealing", "deposit", "taps", "constant"]},
        "schedule": {"type": "integer"},  # saved configurations the bed is to reach, tap 0 included
        "start": {"type": "object", "required": ["log", "tap"],  # a constant run's parent and tap
                  "properties": {"log": {"type": "string"}, "tap": {"type": "integer"}}},
        "units": {"type": "object"},
    },
}
TAP_SCHEMA = {
    "$schema": "http://json-schema.org/draft-07/schema#",
    "title": "arches tap",
    "type": "object",
    "required": ["event", "tap", "phase", "gamma", "amplitude", "step", "time"],
    "properties": {
        "event": {"enum": ["started", "settled", "unsettled"]},
        "tap": {"type": "integer"},
        "phase": {"enum": ["deposit", "up", "down", "start", "constant"]},
        "branch": {"enum": ["deposit", "irreversible", "reversible", "constant"]},
        "cycle": {"type": "integer"},
        "gamma": {"type": "number"},
        "amplitude": {"type": "number"},
        "step": {"type": "integer"},
        "time": {"type": "number"},
        "settle_steps": {"type": "integer"},
        "digest": {"type": "string"},
        "n_contacts": {"type": "integer"},
        "n_supported": {"type": "integer"},
        "n_undefined_slots": {"type": "integer"},
        "phi": {"type": "number"},
        "z": {"type": "number"},
    },
}
JSON_SCHEMAS = {RUN: ("arches.Run", RUN_SCHEMA), TAPS: ("arches.Tap", TAP_SCHEMA)}

_JSON_TYPES = {"object": dict, "integer": int, "number": (int, float), "string": str}


def schema_problem(value, schema: dict, where: str = "", strict: bool = False) -> str | None:
    """Where value breaks the part of JSON Schema that these schemas use (type, const, enum,
    required, properties), or None; strict also refuses a key the schema does not declare (the
    writer's test: a reader stays open to fields a later version adds)."""
    if "type" in schema and (isinstance(value, bool) or not isinstance(value, _JSON_TYPES[schema["type"]])):
        return f"{where or 'the message'} must be of type {schema['type']}, got {value!r:.40}"
    if "const" in schema and value != schema["const"]:
        return f"{where or 'the message'} must be {schema['const']!r}, got {value!r:.40}"
    if "enum" in schema and value not in schema["enum"]:
        return f"{where or 'the message'} must be one of {', '.join(map(repr, schema['enum']))}, got {value!r:.40}"
    if "properties" in schema:
        missing = sorted(set(schema.get("required", ())) - set(value))
        if missing:
            return f"{where or 'the message'} has no {missing[0]!r}"
        extra = sorted(set(value) - set(schema["properties"]))
        if strict and extra:
            return f"{where or 'the message'} has {extra[0]!r}, which its schema does not declare"
        for key, item in value.items():
            if key in schema["properties"]:
                problem = schema_problem(item, schema["properties"][key], f"{where}.{key}".lstrip("."), strict)
                if problem:
                    return problem
    return None


UNITS = {"length": "d (disk diameter)", "mass": "m (disk mass)", "time": "sqrt(d/g)",
         "log_time": "ns of simulation time, one time unit counted as one second"}


def program_version() -> str:
    try:
        return metadata.version("arches")
    except metadata.PackageNotFoundError:
        return "unknown"


def log_time(t: float) -> int:
    """Nanoseconds of simulation time (the time unit counts as one second)."""
    return int(round(t * 1e9))


def encode_json(value: dict) -> bytes:
    return json.dumps(value, sort_keys=True, separators=(",", ":")).encode()
