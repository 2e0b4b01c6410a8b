"""Reads a bed's MCAP log record by record, tolerating a file cut short by a killed run.

The reader streams the file instead of using its summary, so a log without a footer (the
writer was killed) reads up to its last complete chunk; `truncated` then says so. A file that
is not MCAP, an MCAP file that is not an arches log, a newer format version, or a message that
does not decode all raise LogError with one line.
"""
from __future__ import annotations

import json
import math
import struct
from pathlib import Path
from typing import Iterator

import zstandard
from mcap.exceptions import McapError
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader

from pipeline import log_schema as S
from pipeline.protobuf import DecodeError

# What a stream cut at an arbitrary byte raises: a short read, a record that runs past the
# end, a chunk whose compressed bytes stop early, or a CRC that no longer matches.
_CUT = (McapError, struct.error, EOFError, zstandard.ZstdError)


class LogError(ValueError):
    """A log that cannot be read; the message is one line that names the file."""


MCAP_MAGIC = b"\x89MCAP0\r\n"


def may_be_log(path: Path) -> bool:
    """Whether the file starts as an MCAP file does (or is one cut before its magic was whole)."""
    with open(path, "rb") as f:
        head = f.read(len(MCAP_MAGIC))
    return head == MCAP_MAGIC[:len(head)]


class LogReader:
    """Messages of one log in file order, decoded: (topic, log_time, value)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.truncated = False
        self.run: dict | None = None
        if not self.path.is_file():
            raise LogError(f"{self.path}: no such log file")
        with open(self.path, "rb") as f:
            if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                raise LogError(f"{self.path}: not an MCAP file")
        first = next(self.messages(), None)
        if first is None or first[0] != S.RUN:
            raise LogError(f"{self.path}: not an arches log (no /run message at its start)")

    def messages(self) -> Iterator[tuple[str, int, object]]:
        """(topic, log_time, decoded value) in file order."""
        for topic, ns, data in self.raw_messages():
            yield topic, ns, self._decode(topic, data)

    def raw_messages(self) -> Iterator[tuple[str, int, bytes]]:
        """(topic, log_time, undecoded bytes) in file order, up to the end or the cut."""
        channels: dict[int, str] = {}
        with open(self.path, "rb") as f:
            records = StreamReader(f, validate_crcs=True).records
            while True:
                try:
                    record = next(records)
                except StopIteration:
                    return
                except _CUT:
                    self.truncated = True
                    return
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Message):
                    topic = channels.get(record.channel_id)
                    if topic in S.TOPICS:
                        yield topic, record.log_time, record.data

    def decode(self, topic: str, data: bytes):
        return self._decode(topic, data)

    def _decode(self, topic: str, data: bytes):
        try:
            if topic in S.JSON_SCHEMAS:
                value = json.loads(data)
            else:
                value = S.PROTO_MESSAGES[topic].decode(data)
        except (ValueError, DecodeError) as exc:
            raise LogError(f"{self.path}: a {topic} message does not decode ({exc})") from None
        if topic == S.RUN:
            self._check_run(value)
        return value

    def _check_run(self, run) -> None:
        if not isinstance(run, dict) or run.get("format") != S.FORMAT:
            raise LogError(f"{self.path}: not an arches log (its /run message is not {S.FORMAT})")
        version = run.get("format_version")
        if isinstance(version, bool) or not isinstance(version, int):
            raise LogError(f"{self.path}: its /run message gives no integer format_version ({version!r})")
        if version > S.FORMAT_VERSION:
            raise LogError(f"{self.path}: log format version {version} is newer than this arches reads "
                           f"({S.FORMAT_VERSION}); upgrade arches (program {S.program_version()})")
        # Everything downstream reads the scene. Its shape is checked here, not today's rules
        # for a new scene: a log recorded under older rules must stay readable.
        scene = run.get("scene")
        if not isinstance(scene, dict):
            raise LogError(f"{self.path}: its /run message holds no scene table")
        n = scene.get("n_particles")
        if isinstance(n, bool) or not isinstance(n, int) or n <= 0:
            raise LogError(f"{self.path}: its /run message's scene.n_particles must be a positive integer, got {n!r}")
        for key in ("box_width", "diameter"):
            value = scene.get(key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < math.inf:
                raise LogError(f"{self.path}: its /run message's scene.{key} must be a positive number, got {value!r}")
        self.run = run
