"""Protobuf wire format for columnar messages: packed fixed-width arrays, written with numpy.

Every bulk message of the logs is a proto3 message whose fields are packed repeated
`double`, `sfixed64` or `sfixed32` arrays (or single values of those types). Fixed-width
packed fields are a contiguous little-endian array on the wire, so encoding is `tobytes` and
decoding is `frombuffer`: an order of magnitude faster than a protobuf runtime building the
same message from Python lists, with bytes that any protobuf reader decodes (the tests check
this against the protobuf package). The schema travels in the log as a FileDescriptorSet.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# FieldDescriptorProto.Type values and the wire format of each type.
TYPES = {"double": (1, "<f8", 1), "sfixed64": (16, "<i8", 1), "sfixed32": (15, "<i4", 5)}
WIRE_VARINT, WIRE_FIXED64, WIRE_LEN, WIRE_FIXED32 = 0, 1, 2, 5


class DecodeError(ValueError):
    """Bytes that are not a message of the expected schema."""


@dataclass(frozen=True)
class Field:
    name: str
    number: int
    type: str  # a key of TYPES
    repeated: bool = True


@dataclass(frozen=True)
class MessageType:
    name: str  # unqualified; the package is added by file_descriptor_set
    fields: tuple[Field, ...]

    def encode(self, values: dict) -> bytes:
        out = bytearray()
        for f in self.fields:
            _, dtype, wire = TYPES[f.type]
            if f.repeated:
                data = np.ascontiguousarray(values[f.name], dtype=dtype).reshape(-1).tobytes()
                if data:
                    out += _varint((f.number << 3) | WIRE_LEN) + _varint(len(data)) + data
            else:
                out += _varint((f.number << 3) | wire) + np.array(values[f.name], dtype=dtype).tobytes()
        return bytes(out)

    def decode(self, data: bytes) -> dict:
        """Field name -> numpy array (repeated) or scalar; absent fields are empty or zero."""
        by_number = {f.number: f for f in self.fields}
        parts: dict[int, list] = {f.number: [] for f in self.fields}
        pos, end = 0, len(data)
        mv = memoryview(data)
        while pos < end:
            key, pos = _read_varint(mv, pos)
            number, wire = key >> 3, key & 7
            if wire == WIRE_LEN:
                length, pos = _read_varint(mv, pos)
                chunk = mv[pos:pos + length]
                pos += length
            elif wire == WIRE_FIXED64:
                chunk = mv[pos:pos + 8]
                pos += 8
            elif wire == WIRE_FIXED32:
                chunk = mv[pos:pos + 4]
                pos += 4
            elif wire == WIRE_VARINT:
                _, pos = _read_varint(mv, pos)
                chunk = None
            else:
                raise DecodeError(f"unsupported protobuf wire type {wire}")
            if pos > end:
                raise DecodeError(f"{self.name}: message ends inside a field")
            f = by_number.get(number)
            if f is None or chunk is None:
                continue  # unknown fields are skipped, as protobuf readers do
            dtype = TYPES[f.type][1]
            if len(chunk) % np.dtype(dtype).itemsize:
                raise DecodeError(f"{self.name}.{f.name}: {len(chunk)} bytes is not a whole number of values")
            parts[number].append(chunk)
        out = {}
        for f in self.fields:
            dtype = TYPES[f.type][1]
            raw = b"".join(parts[f.number])
            values = np.frombuffer(raw, dtype=dtype).copy()
            if f.repeated:
                out[f.name] = values
            else:
                out[f.name] = values[-1].item() if len(values) else values.dtype.type(0).item()
        return out


def file_descriptor_set(package: str, filename: str, messages) -> bytes:
    """A serialized google.protobuf.FileDescriptorSet declaring `messages` (proto3)."""
    file_proto = _string(1, filename) + _string(2, package)
    for m in messages:
        body = _string(1, m.name)
        for f in m.fields:
            field = (_string(1, f.name) + _varint_field(3, f.number) + _varint_field(4, 3 if f.repeated else 1)
                     + _varint_field(5, TYPES[f.type][0]) + _string(10, _json_name(f.name)))
            body += _bytes_field(2, field)
        file_proto += _bytes_field(4, body)
    file_proto += _string(12, "proto3")
    return _bytes_field(1, file_proto)


def _json_name(name: str) -> str:
    head, *rest = name.split("_")
    return head + "".join(p.capitalize() for p in rest)


def _varint(value: int) -> bytes:
    out = bytearray()
    while True:
        byte = value & 0x7F
        value >>= 7
        if value:
            out.append(byte | 0x80)
        else:
            out.append(byte)
            return bytes(out)


def _read_varint(mv, pos: int):
    result = shift = 0
    while True:
        if pos >= len(mv) or shift > 63:
            raise DecodeError("message ends inside a varint")
        byte = mv[pos]
        pos += 1
        result |= (byte & 0x7F) << shift
        if not byte & 0x80:
            return result, pos
        shift += 7


def _varint_field(number: int, value: int) -> bytes:
    return _varint(number << 3 | WIRE_VARINT) + _varint(value)


def _bytes_field(number: int, payload: bytes) -> bytes:
    return _varint(number << 3 | WIRE_LEN) + _varint(len(payload)) + payload


def _string(number: int, text: str) -> bytes:
    return _bytes_field(number, text.encode())
