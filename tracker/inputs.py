"""Checks of what the tracker's public functions are given: arrays that describe one bed.

The reducer and the measures are plain numpy, and numpy indexes a wrong-shaped or out-of-range
array without complaint or with an error about something else; these turn that into one line.
"""
from __future__ import annotations

import numpy as np

from tracker.events import UNDEFINED


def checked_supports(n_left, n_right) -> tuple[np.ndarray, np.ndarray]:
    """n_left and n_right as int64 arrays, after checking that they describe one bed: the same
    length N, each entry a disk index, -1 (wall or base) or -2 (undefined), none the disk itself."""
    n_left, n_right = np.asarray(n_left), np.asarray(n_right)
    if n_left.ndim != 1 or n_left.shape != n_right.shape:
        raise ValueError(f"n_left and n_right must be 1-D of one length, got shapes {n_left.shape} and {n_right.shape}")
    n = len(n_left)
    for name, a in (("n_left", n_left), ("n_right", n_right)):
        if a.size and (a.dtype.kind not in "iu" or a.min() < UNDEFINED or a.max() >= n):
            raise ValueError(f"{name} must hold disk indices below {n}, -1 or -2")
        if np.any(a == np.arange(n)):
            raise ValueError(f"{name} makes disk {int(np.argmax(a == np.arange(n)))} its own support")
    return n_left.astype(np.int64), n_right.astype(np.int64)


def checked_positions(positions) -> np.ndarray:
    """Positions as a float64 array of shape (N, 2) with N >= 1 (one row per disk: x, y)."""
    out = np.asarray(positions, dtype=np.float64)
    if out.ndim != 2 or out.shape[1] != 2 or len(out) == 0:
        raise ValueError(f"positions must have shape (N, 2), one row (x, y) per disk, got {out.shape}")
    return out
