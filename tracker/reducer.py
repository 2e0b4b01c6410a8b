"""The pure reducer: (state, event batch) -> state. Rebuilds contacts and supports from events.

Replaying a log folds its /events/contact and /events/support batches in order; at every
settled tap the fold must reproduce the digest the simulator wrote (DESIGN.md Sec. 5). The
reducer never changes its inputs and checks every transition, so a corrupt or foreign event
stream is reported (ReplayError, one line) instead of yielding a wrong state.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tracker.contacts import WALL_CODES, key_pairs, pair_keys
from tracker.digest import digest
from tracker.events import CLOSE, OPEN, SIDE_LEFT, SIDE_RIGHT, UNDEFINED, EventBatch
from tracker.inputs import checked_supports


class ReplayError(ValueError):
    """An event stream that does not fold: out of order, out of range or inconsistent."""


@dataclass(frozen=True)
class TrackerState:
    """Contacts (sorted keys, tracker.contacts) and supports of every disk after the events
    folded so far; contact_step and support_step are the steps of the last of each kind."""

    n_particles: int
    contacts: np.ndarray
    n_left: np.ndarray
    n_right: np.ndarray
    contact_step: int = 0
    support_step: int = 0

    def __post_init__(self):
        # Read-only views: states share arrays (a batch without contact events keeps the
        # contacts it was given), so an edit in place would change every state that holds one.
        for name in ("contacts", "n_left", "n_right"):
            view = np.asarray(getattr(self, name)).view()
            view.flags.writeable = False
            object.__setattr__(self, name, view)

    @classmethod
    def initial(cls, n_particles: int) -> "TrackerState":
        """No contacts, every support undefined: the paper's start (Sec. III)."""
        return cls(n_particles, np.zeros(0, np.int64), np.full(n_particles, UNDEFINED, np.int64),
                   np.full(n_particles, UNDEFINED, np.int64))

    @classmethod
    def from_configuration(cls, n_left, n_right, contact_keys, step: int = 0) -> "TrackerState":
        """A state given outright (a bed that starts from another bed's saved configuration);
        supports and contact keys are checked (ReplayError) as the events that would build them."""
        try:
            n_left, n_right = checked_supports(n_left, n_right)
        except ValueError as exc:
            raise ReplayError(str(exc)) from None
        n = len(n_left)
        keys = np.unique(np.asarray(contact_keys, dtype=np.int64))
        if np.any(_impossible_pairs(n, *key_pairs(n, keys))):
            raise ReplayError(f"a contact key does not name a pair of {n} disks (i < j) or a disk and a wall")
        return cls(n, keys, n_left, n_right, step, step)

    def digest(self) -> str:
        return digest(self.n_left, self.n_right, self.contacts)


def reduce(state: TrackerState, batch: EventBatch) -> TrackerState:
    """The state after applying one batch of contact and support events (inputs untouched)."""
    contacts = _apply_contacts(state, batch.contact)
    n_left, n_right = _apply_supports(state, batch.support)
    c_step = int(batch.contact["step"][-1]) if len(batch.contact) else state.contact_step
    s_step = int(batch.support["step"][-1]) if len(batch.support) else state.support_step
    return TrackerState(state.n_particles, contacts, n_left, n_right, c_step, s_step)


def fold(state: TrackerState, batches) -> TrackerState:
    for batch in batches:
        state = reduce(state, batch)
    return state


def _check_steps(last: int, steps: np.ndarray, what: str) -> None:
    if np.any(np.diff(steps) < 0):
        raise ReplayError(f"{what} events are not in step order")
    if steps[0] < last:
        raise ReplayError(f"{what} event at step {int(steps[0])} comes after step {last}")


def _impossible_pairs(n: int, i, j) -> np.ndarray:
    """Which (i, j) name no contact of n disks: disk pairs come as i < j, walls as j < 0."""
    return (i < 0) | (i >= n) | (j < -WALL_CODES) | (j >= n) | ((j >= 0) & (j <= i))


def _apply_contacts(state: TrackerState, events: np.ndarray) -> np.ndarray:
    if len(events) == 0:
        return state.contacts
    n = state.n_particles
    _check_steps(state.contact_step, events["step"], "contact")
    i, j, kind = events["i"], events["j"], events["kind"]
    bad = _impossible_pairs(n, i, j) | ((kind != OPEN) & (kind != CLOSE))
    if np.any(bad):
        k = int(np.argmax(bad))
        raise ReplayError(f"contact event {k} names an impossible pair ({int(i[k])}, {int(j[k])}) or kind {int(kind[k])}")
    keys = pair_keys(n, i, j)
    order = np.lexsort((np.arange(len(keys)), keys))  # group by pair, keep time order inside
    keys_sorted, kinds_sorted = keys[order], kind[order]
    first = np.ones(len(keys), bool)
    first[1:] = keys_sorted[1:] != keys_sorted[:-1]
    was_open = np.isin(keys_sorted[first], state.contacts, assume_unique=False)
    expected_first = np.where(was_open, CLOSE, OPEN)
    alternates = kinds_sorted[1:][~first[1:]] != kinds_sorted[:-1][~first[1:]]
    if np.any(kinds_sorted[first] != expected_first) or not np.all(alternates):
        raise ReplayError("contact events do not alternate open/close for some pair (corrupt or foreign log)")
    last = np.ones(len(keys), bool)
    last[:-1] = first[1:]
    final_keys, final_kind = keys_sorted[last], kinds_sorted[last]
    kept = np.setdiff1d(state.contacts, final_keys[final_kind == CLOSE], assume_unique=True)
    return np.union1d(kept, final_keys[final_kind == OPEN])


def _apply_supports(state: TrackerState, events: np.ndarray):
    n_left, n_right = state.n_left.copy(), state.n_right.copy()
    if len(events) == 0:
        return n_left, n_right
    n = state.n_particles
    _check_steps(state.support_step, events["step"], "support")
    i, side, old, new = events["i"], events["side"], events["old"], events["new"]
    bad = ((i < 0) | (i >= n) | ((side != SIDE_LEFT) & (side != SIDE_RIGHT)) | (old < UNDEFINED) | (old >= n)
           | (new < UNDEFINED) | (new >= n) | (old == new) | (new == i))
    if np.any(bad):
        k = int(np.argmax(bad))
        raise ReplayError(f"support event {k} is impossible (disk {int(i[k])}, side {int(side[k])}, "
                          f"{int(old[k])} -> {int(new[k])})")
    slot = 2 * i + side
    order = np.lexsort((np.arange(len(slot)), slot))
    slot_s, old_s, new_s = slot[order], old[order], new[order]
    first = np.ones(len(slot), bool)
    first[1:] = slot_s[1:] != slot_s[:-1]
    current = np.stack([n_left, n_right], axis=1).reshape(-1)
    chained = old_s[1:][~first[1:]] == new_s[:-1][~first[1:]]
    if np.any(current[slot_s[first]] != old_s[first]) or not np.all(chained):
        raise ReplayError("support events do not chain (an old value differs from the state; corrupt or foreign log)")
    last = np.ones(len(slot), bool)
    last[:-1] = first[1:]
    current[slot_s[last]] = new_s[last]
    pairs = current.reshape(-1, 2)
    return pairs[:, 0].copy(), pairs[:, 1].copy()
