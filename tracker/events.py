"""The event vocabulary shared by the simulator, the logs and the reducer (DESIGN.md Sec. 5).

Contact events: disk i and partner j started (OPEN) or stopped (CLOSE) touching at a step,
contact meaning strictly positive overlap. A partner j >= 0 is a disk (then i < j); a negative
j names a wall of the box: BASE, LEFT_WALL or RIGHT_WALL.

Support events: at a step, side (SIDE_LEFT or SIDE_RIGHT) of disk i changed from old to new,
in the paper's codes: a disk index, WALL (-1, a side wall or the base) or UNDEFINED (-2).
"""
from typing import NamedTuple

import numpy as np

OPEN = 1
CLOSE = 0

BASE = -1
LEFT_WALL = -2
RIGHT_WALL = -3
WALL_NAMES = {BASE: "base", LEFT_WALL: "left wall", RIGHT_WALL: "right wall"}

SIDE_LEFT = 0
SIDE_RIGHT = 1
WALL = -1
UNDEFINED = -2

# The simulator fills int64 (n, 4) and (n, 5) buffers in these column orders and views them
# with these dtypes, so handing out a batch copies nothing.
CONTACT_EVENT = np.dtype([("step", "<i8"), ("kind", "<i8"), ("i", "<i8"), ("j", "<i8")])
SUPPORT_EVENT = np.dtype([("step", "<i8"), ("i", "<i8"), ("side", "<i8"), ("old", "<i8"), ("new", "<i8")])


def _view(rows, dtype) -> np.ndarray:
    width = len(dtype.names)
    rows = np.ascontiguousarray(rows, dtype=np.int64).reshape(-1, width)
    return rows.view(dtype).reshape(-1)


def contact_batch(rows) -> np.ndarray:
    """View (n, 4) int64 rows of (step, kind, i, j) as a CONTACT_EVENT batch."""
    return _view(rows, CONTACT_EVENT)


def support_batch(rows) -> np.ndarray:
    """View (n, 5) int64 rows of (step, i, side, old, new) as a SUPPORT_EVENT batch."""
    return _view(rows, SUPPORT_EVENT)


class EventBatch(NamedTuple):
    """Contact and support events of the same steps, each in step order."""

    contact: np.ndarray
    support: np.ndarray

    @classmethod
    def empty(cls) -> "EventBatch":
        return cls(contact_batch(np.zeros((0, 4))), support_batch(np.zeros((0, 5))))

    @classmethod
    def concatenate(cls, batches) -> "EventBatch":
        batches = list(batches)
        if not batches:
            return cls.empty()
        return cls(np.concatenate([b.contact for b in batches]), np.concatenate([b.support for b in batches]))
