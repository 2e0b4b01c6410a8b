"""The event vocabulary shared by the simulator, the logs and the reducer (DESIGN.md Sec. 5).

A contact event says that disk i and partner j started (OPEN) or stopped (CLOSE) touching at a
step, contact meaning strictly positive overlap. A partner j >= 0 is a disk (then i < j); a
negative j names a wall of the box: BASE, LEFT_WALL or RIGHT_WALL.
"""
import numpy as np

OPEN = 1
CLOSE = 0

BASE = -1
LEFT_WALL = -2
RIGHT_WALL = -3
WALL_NAMES = {BASE: "base", LEFT_WALL: "left wall", RIGHT_WALL: "right wall"}

# One row per event; the simulator fills an int64 (n, 4) buffer in this column order and
# views it with this dtype, so no copy is made when a batch is handed out.
CONTACT_EVENT = np.dtype([("step", "<i8"), ("kind", "<i8"), ("i", "<i8"), ("j", "<i8")])


def contact_batch(rows: np.ndarray) -> np.ndarray:
    """View an (n, 4) int64 array of (step, kind, i, j) rows as a CONTACT_EVENT batch."""
    rows = np.ascontiguousarray(rows, dtype=np.int64).reshape(-1, 4)
    return rows.view(CONTACT_EVENT).reshape(-1)
