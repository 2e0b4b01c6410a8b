"""Replay: fold a log's events through the pure reducer and check every settled digest."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from pipeline import log_schema as S
from pipeline.log_reader import LogError, LogReader
from tracker import arches as A
from tracker.contacts import pair_keys
from tracker.events import UNDEFINED, EventBatch, contact_batch, support_batch
from tracker.reducer import ReplayError, TrackerState, reduce


@dataclass
class ReplayedTap:
    """A saved configuration as rebuilt from the events, with its check against the log."""

    tap: int
    phase: str
    gamma: float
    settled: bool
    step: int
    digest_ok: bool
    state: TrackerState
    events: int = 0  # events folded since the previous saved configuration
    branch: str = ""
    cycle: int = 0
    info: dict = field(default_factory=dict)  # the /taps message of this configuration
    frame: dict | None = None

    @property
    def n_contacts(self) -> int:
        return len(self.state.contacts)

    @property
    def n_supported(self) -> int:
        s = self.state
        return int(np.count_nonzero((s.n_left != UNDEFINED) & (s.n_right != UNDEFINED)))

    @property
    def arches(self) -> list[np.ndarray]:
        return A.arches(self.state.n_left, self.state.n_right)


@dataclass
class ReplayResult:
    path: Path
    run: dict
    taps: list[ReplayedTap] = field(default_factory=list)
    truncated: bool = False
    events: int = 0

    @property
    def ok(self) -> bool:
        return all(t.digest_ok for t in self.taps)


def _contact_events(m: dict) -> np.ndarray:
    return contact_batch(np.stack([m["step"], m["kind"], m["i"], m["j"]], axis=1))


def _support_events(m: dict) -> np.ndarray:
    return support_batch(np.stack([m["step"], m["i"], m["side"], m["old_value"], m["new_value"]], axis=1))


# Logs written before /taps carried the branch name it from the phase (deposit, constant).
_BRANCH_OF_PHASE = {"deposit": "deposit", "constant": "constant", "start": "constant"}


def _state_of_checkpoint(n: int, value: dict) -> TrackerState:
    wall_touch = np.asarray(value["wall_touch"]).reshape(n, 3)
    disk, wall = np.nonzero(wall_touch)
    keys = np.concatenate([pair_keys(n, value["pair_i"], value["pair_j"]), pair_keys(n, disk, -1 - wall)])
    return TrackerState.from_configuration(value["n_left"], value["n_right"], keys, int(value["step"]))


def replay_log(path: str | Path, on_tap: Callable[[ReplayedTap], None] | None = None,
               keep_frames: bool = False) -> ReplayResult:
    """Fold every event of the log; at each settled (or unsettled) tap compare digests.

    A log cut short replays up to its last complete tap (result.truncated says it was cut).
    Raises LogError for unreadable or inconsistent logs.
    """
    reader = LogReader(path)
    result = ReplayResult(Path(path), reader.run)
    n = int(reader.run["scene"]["n_particles"])
    # A bed that starts from another bed's configuration (a constant-Gamma run) takes its
    # first state from its first checkpoint; every other bed starts empty.
    state = None if reader.run.get("start") else TrackerState.initial(n)
    pending = pending_frame = None
    empty_c, empty_s = EventBatch.empty()

    def saved(value):
        tap = ReplayedTap(tap=value["tap"], phase=value["phase"], gamma=value["gamma"],
                          settled=value["event"] == "settled", step=value["step"],
                          digest_ok=state.digest() == value.get("digest"), state=state,
                          events=result.events - sum(t.events for t in result.taps),
                          branch=value.get("branch") or _BRANCH_OF_PHASE.get(value["phase"], ""),
                          cycle=value.get("cycle", 0), info=value)
        result.taps.append(tap)
        if on_tap is not None:
            on_tap(tap)

    try:
        for topic, _, value in reader.messages():
            if state is None:
                if topic == S.TAPS and value.get("event") in ("settled", "unsettled"):
                    pending = value
                elif topic == S.FRAMES:
                    pending_frame = value
                elif topic == S.CHECKPOINT:
                    state = _state_of_checkpoint(n, value)
                    if pending is not None:
                        saved(pending)
                        if keep_frames and pending_frame is not None:
                            result.taps[-1].frame = pending_frame
                continue
            if topic == S.CONTACT:
                state = reduce(state, EventBatch(_contact_events(value), empty_s))
                result.events += len(value["step"])
            elif topic == S.SUPPORT:
                state = reduce(state, EventBatch(empty_c, _support_events(value)))
                result.events += len(value["step"])
            elif topic == S.TAPS and value.get("event") in ("settled", "unsettled"):
                saved(value)
            elif (topic == S.FRAMES and keep_frames and result.taps and value["tap"] == result.taps[-1].tap
                  and value["step"] == result.taps[-1].step):
                result.taps[-1].frame = value  # the settled frame follows its /taps message
    except ReplayError as exc:
        raise LogError(f"{path}: {exc}") from None
    except (KeyError, TypeError) as exc:
        raise LogError(f"{path}: a message lacks a field the format requires ({exc})") from None
    result.truncated = reader.truncated
    return result
