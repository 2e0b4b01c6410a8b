"""Arches from supports (paper Sec. III): chains of mutually stable disks.

Disks i and j are mutually stable when each supports the other. A disk's left support is on
its left, so a mutual link joins j = n_left(i) and i = n_right(j): every disk has at most one
link on each side, and arches are chains read left to right. A disk in no mutual pair is an
arch of size 1 (counted in n(1), never listed as an arch).
"""
from __future__ import annotations

import numpy as np

from tracker.inputs import checked_positions, checked_supports


def mutual_pairs(n_left, n_right) -> np.ndarray:
    """(M, 2) array of mutually stable pairs (left disk, right disk), sorted by the left disk."""
    n_left, n_right = checked_supports(n_left, n_right)
    i = np.nonzero(n_left >= 0)[0]
    j = n_left[i]
    mutual = n_right[j] == i
    out = np.stack([j[mutual], i[mutual]], axis=1)
    return out[np.argsort(out[:, 0], kind="stable")]


def arches(n_left, n_right) -> list[np.ndarray]:
    """Every arch of two or more disks, as its members from left to right, ordered by left end."""
    n = len(n_left)
    pairs = mutual_pairs(n_left, n_right)
    right_of = np.full(n, -1, np.int64)
    has_left = np.zeros(n, bool)
    right_of[pairs[:, 0]] = pairs[:, 1]
    has_left[pairs[:, 1]] = True
    out = []
    for start in np.nonzero((right_of >= 0) & ~has_left)[0]:
        members = [int(start)]
        while right_of[members[-1]] >= 0:
            members.append(int(right_of[members[-1]]))
        out.append(np.array(members, np.int64))
    return out


def arch_labels(n: int, arch_list) -> np.ndarray:
    """For each disk, the index of its arch in arch_list, -1 if it is in none."""
    labels = np.full(n, -1, np.int64)
    for k, members in enumerate(arch_list):
        labels[members] = k
    return labels


def size_distribution(n: int, arch_list) -> np.ndarray:
    """n(s) for s = 0..n: the number of arches of s disks; n(1) counts disks in no arch."""
    counts = np.zeros(n + 1, np.int64)
    in_arch = 0
    for members in arch_list:
        counts[len(members)] += 1
        in_arch += len(members)
    counts[1] = n - in_arch
    return counts


def spans(positions, arch_list) -> np.ndarray:
    """Horizontal span |x(right end) - x(left end)| of each arch, in d."""
    x = checked_positions(positions)[:, 0]
    return np.array([abs(x[m[-1]] - x[m[0]]) for m in arch_list], dtype=np.float64)
