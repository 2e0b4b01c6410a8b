"""Stabilizing pairs from a static configuration (paper Sec. V), in plain numpy.

For disk i, a stabilizing pair is a left contact and a right contact such that the centre of
i lies strictly above the chord joining the two contact points (geometry as in DESIGN.md
Sec. 3: the middle of the overlap for a disk, the point at the height of i for a side wall).
A base contact makes a disk stable by itself: its only pair is (WALL, WALL).
"""
from __future__ import annotations

import numpy as np

from tracker.events import BASE, LEFT_WALL, RIGHT_WALL, WALL


def contact_point(positions, i: int, partner: int, box_width: float) -> tuple[float, float]:
    """Where i touches `partner`: a disk index, or LEFT_WALL / RIGHT_WALL (contact codes)."""
    x, y = positions[i]
    if partner == LEFT_WALL:
        return 0.0, y
    if partner == RIGHT_WALL:
        return box_width, y
    return 0.5 * (x + positions[partner][0]), 0.5 * (y + positions[partner][1])


def above_chord(positions, i: int, left: int, right: int, box_width: float) -> bool:
    xl, yl = contact_point(positions, i, left, box_width)
    xr, yr = contact_point(positions, i, right, box_width)
    x, y = positions[i]
    return (y - yl) * (xr - xl) > (yr - yl) * (x - xl)


def stabilizing_pairs(positions, i: int, partners, box_width: float) -> list[tuple[int, int]]:
    """Every (left, right) pair of i's contacts that holds it up, in support codes
    (disk index or WALL); `partners` are i's contacts in contact codes (walls negative)."""
    positions = np.asarray(positions)
    partners = [int(p) for p in partners]
    if BASE in partners:
        return [(WALL, WALL)]
    x = positions[i][0]
    lefts = [p for p in partners if p >= 0 and positions[p][0] < x] + ([LEFT_WALL] if LEFT_WALL in partners else [])
    rights = [p for p in partners if p >= 0 and positions[p][0] > x] + ([RIGHT_WALL] if RIGHT_WALL in partners else [])
    pairs = []
    for left in lefts:
        for right in rights:
            if left < 0 and right < 0:
                continue  # two side walls cannot both touch one disk in a box wider than d
            if above_chord(positions, i, left, right, box_width):
                pairs.append((left if left >= 0 else WALL, right if right >= 0 else WALL))
    return pairs
