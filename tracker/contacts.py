"""The contact set as a sorted array of int64 keys, one per touching pair (i, j).

A partner j >= -3 (a disk, or a wall code of tracker.events) and a disk i < n map to the key
i * (n + 3) + (j + 3); sorted keys make set operations vectorised and the digest canonical.
"""
import numpy as np

WALL_CODES = 3  # BASE, LEFT_WALL, RIGHT_WALL take the partner codes -1, -2, -3


def pair_keys(n: int, i, j) -> np.ndarray:
    return np.asarray(i, dtype=np.int64) * (n + WALL_CODES) + (np.asarray(j, dtype=np.int64) + WALL_CODES)


def key_pairs(n: int, keys) -> tuple[np.ndarray, np.ndarray]:
    keys = np.asarray(keys, dtype=np.int64)
    return keys // (n + WALL_CODES), keys % (n + WALL_CODES) - WALL_CODES


def contact_set(n: int, i, j) -> np.ndarray:
    """Sorted unique keys of the contacts (i, j)."""
    return np.unique(pair_keys(n, i, j))


def per_disk_counts(n: int, keys) -> np.ndarray:
    """Contacts of each disk: a disk-disk contact counts for both disks, a wall contact once."""
    i, j = key_pairs(n, keys)
    return np.bincount(i, minlength=n) + np.bincount(j[j >= 0], minlength=n)
