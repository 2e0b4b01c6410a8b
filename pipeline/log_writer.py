"""Writes one bed's MCAP log (topics in pipeline/log_schema.py), incrementally.

Messages go into zstd chunks; `end_tap` closes the chunk after each settled configuration, so
a run killed at any moment leaves a file that replays up to its last complete tap.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer

from pipeline import log_schema as S
from tracker.events import EventBatch


class LogWriter:
    """An open log: `run` info first, then events, taps, frames and checkpoints."""

    def __init__(self, path: str | Path, run: dict | None):
        """Open a new log; with run None the caller copies an old log's /run (see copy)."""
        self.path = Path(path)
        self._file = open(self.path, "wb")
        self._mcap = Writer(self._file, compression=CompressionType.ZSTD)
        self._mcap.start(profile="", library=f"arches {S.program_version()}")
        self._channels = {}
        proto_schema = {}
        for topic in S.TOPICS:
            if topic in S.JSON_SCHEMAS:
                name, schema = S.JSON_SCHEMAS[topic]
                sid = self._mcap.register_schema(name, "jsonschema", json.dumps(schema).encode())
                self._channels[topic] = self._mcap.register_channel(topic, "json", sid)
            else:
                message = S.PROTO_MESSAGES[topic]
                name = f"{S.PACKAGE}.{message.name}"
                if name not in proto_schema:
                    proto_schema[name] = self._mcap.register_schema(name, "protobuf", S.DESCRIPTORS)
                self._channels[topic] = self._mcap.register_channel(topic, "protobuf", proto_schema[name])
        if run is not None:
            info = {"format": S.FORMAT, "format_version": S.FORMAT_VERSION,
                    "program_version": S.program_version(), "units": S.UNITS, **run}
            self._json(S.RUN, 0.0, info)
            self._mcap.flush()

    def copy(self, topic: str, ns: int, data: bytes) -> None:
        """Add a message read from another log unchanged (resuming a killed run)."""
        self._mcap.add_message(self._channels[topic], log_time=ns, data=data, publish_time=ns)

    def _add(self, topic: str, t: float, data: bytes) -> None:
        ns = S.log_time(t)
        self._mcap.add_message(self._channels[topic], log_time=ns, data=data, publish_time=ns)

    def _json(self, topic: str, t: float, value: dict) -> None:
        self._add(topic, t, S.encode_json(value))

    def events(self, batch: EventBatch, t: float) -> None:
        c, s = batch.contact, batch.support
        if len(c):
            self._add(S.CONTACT, t, S.CONTACT_EVENTS.encode({"step": c["step"], "kind": c["kind"], "i": c["i"], "j": c["j"]}))
        if len(s):
            self._add(S.SUPPORT, t, S.SUPPORT_EVENTS.encode(
                {"step": s["step"], "i": s["i"], "side": s["side"], "old_value": s["old"], "new_value": s["new"]}))

    def tap(self, t: float, **fields) -> None:
        self._json(S.TAPS, t, fields)

    def frame(self, tap: int, step: int, t: float, box_y: float, positions, angles, velocities, spins) -> None:
        positions, velocities = np.asarray(positions), np.asarray(velocities)
        self._add(S.FRAMES, t, S.FRAME.encode({
            "tap": tap, "step": step, "time": t, "box_y": box_y, "x": positions[:, 0], "y": positions[:, 1],
            "angle": angles, "vx": velocities[:, 0], "vy": velocities[:, 1], "omega": spins}))

    def checkpoint(self, tap: int, step: int, t: float, state: dict) -> None:
        self._add(S.CHECKPOINT, t, S.CHECKPOINT_MSG.encode({"tap": tap, "step": step, **state}))

    def end_tap(self) -> int:
        """Close the chunk and push it to the file: everything so far survives a kill.

        Returns the file size at that point: a cut at or after it keeps this tap.
        """
        self._mcap.flush()
        return self._file.tell()

    def close(self) -> None:
        if self._file.closed:
            return
        self._mcap.finish()
        self._file.close()

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
