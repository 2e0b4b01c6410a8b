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
from tracker.events import EventBatch, contact_batch, support_batch
from tracker.measures import supported_disks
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
        return supported_disks(self.state.n_left, self.state.n_right)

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
    n_taps: int = 0
    all_ok: bool = True

    @property
    def ok(self) -> bool:
        return self.all_ok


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
               keep_frames: bool = False, on_frame: Callable[[dict, TrackerState], None] | None = None,
               keep_taps: bool = True) -> ReplayResult:
    """Fold every event of the log; at each settled (or unsettled) tap compare digests.

    on_tap sees each saved configuration as it is reached, on_frame every logged frame with
    the state of that very step; with keep_taps False nothing is retained (long logs).
    A log cut short replays up to its last complete tap (result.truncated says it was cut).
    Raises LogError for unreadable or inconsistent logs.
    """
    reader = LogReader(path)
    result = ReplayResult(Path(path), reader.run)
    n = int(reader.run["scene"]["n_particles"])
    # A bed that starts from another bed's configuration (a constant-Gamma run) takes its
    # first state from its first checkpoint; every other bed starts empty.
    state = None if reader.run.get("start") else TrackerState.initial(n)
    pending = pending_frame = last = None
    folded_before = 0  # events folded up to the previous saved configuration
    empty_c, empty_s = EventBatch.empty()

    def saved(value):
        nonlocal folded_before, last
        tap = ReplayedTap(tap=value["tap"], phase=value["phase"], gamma=value["gamma"],
                          settled=value["event"] == "settled", step=value["step"],
                          digest_ok=state.digest() == value.get("digest"), state=state,
                          events=result.events - folded_before,
                          branch=value.get("branch") or _BRANCH_OF_PHASE.get(value["phase"], ""),
                          cycle=value.get("cycle", 0), info=value)
        folded_before = result.events
        result.n_taps += 1
        result.all_ok &= tap.digest_ok
        last = tap
        if keep_taps:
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
                            last.frame = pending_frame
                    if on_frame is not None and pending_frame is not None:
                        on_frame(pending_frame, state)
                continue
            if topic == S.CONTACT:
                state = reduce(state, EventBatch(_contact_events(value), empty_s))
                result.events += len(value["step"])
            elif topic == S.SUPPORT:
                state = reduce(state, EventBatch(empty_c, _support_events(value)))
                result.events += len(value["step"])
            elif topic == S.TAPS and value.get("event") in ("settled", "unsettled"):
                saved(value)
            elif topic == S.FRAMES:
                if keep_frames and last is not None and value["tap"] == last.tap and value["step"] == last.step:
                    last.frame = value  # the settled frame follows its /taps message
                if on_frame is not None:
                    on_frame(value, state)
    except ReplayError as exc:
        raise LogError(f"{path}: {exc}") from None
    except (KeyError, TypeError) as exc:
        raise LogError(f"{path}: a message lacks a field the format requires ({exc})") from None
    result.truncated = reader.truncated
    return result
