"""Reads a bed's MCAP log record by record, tolerating a file cut short by a killed run.

The reader streams the file instead of using its summary, so a log without a footer (the
writer was killed) reads up to its last complete chunk; `truncated` then says so. A file that
is not MCAP, an MCAP file that is not an arches log, a newer format version, a message that
does not decode, and a damaged log (one that does not read although it was not cut short) all
raise LogError with one line.
"""
from __future__ import annotations

import json
import math
import os
import struct
from pathlib import Path
from typing import Iterator

import zstandard
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk

from pipeline import log_schema as S
from pipeline.protobuf import DecodeError

# What a stream cut or damaged at an arbitrary byte raises: a short read, a record that runs
# past the end, a chunk whose compressed bytes stop early or do not decompress, a CRC that does
# not match, a name that is not UTF-8, a length too large to read (OverflowError; MemoryError
# when a chunk's inner length is damaged: mcap then allocates what it says, up to 2^64 bytes,
# and the reader holds no more than a chunk otherwise). Which of the two it was, the file's
# bytes tell (_damage).
_UNREADABLE = (McapError, struct.error, EOFError, zstandard.ZstdError, CRCValidationError, UnicodeDecodeError,
               OverflowError, MemoryError)


class LogError(ValueError):
    """A log that cannot be read; the message is one line that names the file."""


class LogCutAtStart(LogError):
    """A log cut before its /run message was whole (its writer was killed at once): it holds
    nothing, so a resume may start it afresh, which it may not do to any other unreadable file."""


MCAP_MAGIC = b"\x89MCAP0\r\n"
_HEAD = 9  # every record starts with its opcode (1 byte) and the length of the rest (8)
# What a writer's finish() ends the file with: the footer record (opcode 2, 20 bytes long), then
# the magic. A log without it was cut short; one with it that does not read is damaged.
_FOOTER_HEAD = b"\x02" + (20).to_bytes(8, "little")
_FOOTER_SIZE = _HEAD + 20


def closed_log_taps(path: Path) -> int | None:
    """The complete taps of a log its writer closed, counted in its MCAP summary (the chunks are
    not read); None for a file that is not such a log: cut short, or no MCAP file at all."""
    with open(path, "rb") as f:
        if not _closed(f):
            return None
        f.seek(0)
        try:
            summary = make_reader(f).get_summary()
        except (*_UNREADABLE, OSError, ValueError):  # a damaged footer sends it to any offset
            return None
    if summary is None or summary.statistics is None:
        return None
    counts = summary.statistics.channel_message_counts
    return sum(counts.get(cid, 0) for cid, channel in summary.channels.items() if channel.topic == S.CHECKPOINT)


def _closed(f) -> bool:
    size = os.fstat(f.fileno()).st_size
    if size < 2 * len(MCAP_MAGIC) + _FOOTER_SIZE:
        return False
    f.seek(size - _FOOTER_SIZE - len(MCAP_MAGIC))
    tail = f.read()
    return tail.startswith(_FOOTER_HEAD) and tail.endswith(MCAP_MAGIC)


def _damage(f, start: int) -> str | None:
    """Where the record at start, which does not read, is damaged; None when it is merely cut
    off by the end of the file. It is damaged when its bytes are all there, or when the writer
    closed the file (a damaged length field can make a record seem to run past the end). A crash
    (not a kill) can leave zeros after the last byte that reached the disk: a record whose bytes
    run into zeros lasting to the end of the file was cut too."""
    size = os.fstat(f.fileno()).st_size
    f.seek(start)
    head = f.read(_HEAD)
    if len(head) == _HEAD:
        end = start + _HEAD + int.from_bytes(head[1:], "little")
        if end <= size and _written(f, size) >= end:
            return f"in bytes {start:,} to {end:,}"
    return f"from byte {start:,}" if _closed(f) else None


def _written(f, size: int) -> int:
    """Where the run of zero bytes that ends the file begins (size when it ends otherwise)."""
    end = size
    while end > 0:
        n = min(1 << 16, end)
        f.seek(end - n)
        kept = len(f.read(n).rstrip(b"\0"))
        if kept:
            return end - n + kept
        end -= n
    return 0


class LogReader:
    """Messages of one log in file order, decoded: (topic, log_time, value)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.truncated = False
        self.run: dict | None = None
        if not self.path.is_file():
            raise LogError(f"{self.path}: no such log file")
        with open(self.path, "rb") as f:
            head = f.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            if not head:
                raise LogCutAtStart(f"{self.path}: the file is empty")
            if MCAP_MAGIC.startswith(head):
                raise LogCutAtStart(f"{self.path}: cut short before its first message")
            raise LogError(f"{self.path}: not an MCAP file")
        first = next(self.messages(), None)
        if first is None and self.truncated:
            raise LogCutAtStart(f"{self.path}: cut short before its first message")
        if first is None or first[0] != S.RUN:
            raise LogError(f"{self.path}: not an arches log (no /run message at its start)")

    def messages(self) -> Iterator[tuple[str, int, object]]:
        """(topic, log_time, decoded value) in file order."""
        for topic, ns, data in self.raw_messages():
            yield topic, ns, self.decode(topic, data)

    def raw_messages(self) -> Iterator[tuple[str, int, bytes]]:
        """(topic, log_time, undecoded bytes) in file order, up to the end or the cut."""
        channels: dict[int, str] = {}
        with open(self.path, "rb") as f:
            # Chunks whole, opened here: the file position is then taken once per chunk, not per
            # message (tell() is a system call: +22% per message when taken for each).
            records = StreamReader(f, validate_crcs=True, emit_chunks=True).records
            while True:
                start = max(f.tell(), len(MCAP_MAGIC))  # where the record about to be read begins
                try:
                    record = next(records)
                    inner = breakup_chunk(record, validate_crc=True) if isinstance(record, Chunk) else (record,)
                except StopIteration:
                    return
                except _UNREADABLE as exc:
                    where = _damage(f, start)
                    if where is not None:
                        reason = ("a length in it is too large to read" if isinstance(exc, MemoryError)
                                  else str(exc) or type(exc).__name__)
                        raise LogError(f"{self.path}: damaged {where} of {os.fstat(f.fileno()).st_size:,}, not "
                                       f"merely cut short ({reason})") from None
                    self.truncated = True
                    return
                for record in inner:
                    if isinstance(record, Channel):
                        channels[record.id] = record.topic
                    elif isinstance(record, Message):
                        topic = channels.get(record.channel_id)
                        if topic in S.TOPICS:
                            yield topic, record.log_time, record.data

    def decode(self, topic: str, data: bytes):
        """One message of this topic decoded from its bytes (LogError if it cannot be)."""
        try:
            if topic in S.JSON_SCHEMAS:
                value = json.loads(data)
            else:
                value = S.PROTO_MESSAGES[topic].decode(data)
        except (ValueError, DecodeError) as exc:
            raise LogError(f"{self.path}: a {topic} message does not decode ({exc})") from None
        if topic == S.RUN:
            self._check_run(value)
        if topic in S.JSON_SCHEMAS:  # what replay and view take from them (a /taps gamma of "x" was a traceback)
            problem = S.schema_problem(value, S.JSON_SCHEMAS[topic][1])
            if problem:
                raise LogError(f"{self.path}: a {topic} message does not follow its schema: {problem}")
        if topic == S.FRAMES:
            n = self.run["scene"]["n_particles"]
            sizes = {name: len(value[name]) for name in ("x", "y", "angle", "vx", "vy", "omega")}
            if set(sizes.values()) != {n}:
                low, high = min(sizes.values()), max(sizes.values())
                held = f"{low}" if low == high else f"{low} to {high}"
                raise LogError(f"{self.path}: a frame of tap {value['tap']} holds {held} values per array "
                               f"for the scene's {n} disks")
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
