"""Stabilizing pairs from a static configuration (paper Sec. V), in plain numpy.

For disk i, a stabilizing pair is a left contact and a right contact such that the centre of
i lies strictly above the chord joining the two contact points (geometry as in DESIGN.md
Sec. 3: the middle of the overlap for a disk, the point at the height of i for a side wall).
A base contact makes a disk stable by itself: its only pair is (WALL, WALL).
"""
from __future__ import annotations

import numpy as np

from tracker.arches import mutual_pairs
from tracker.contacts import key_pairs
from tracker.events import BASE, LEFT_WALL, RIGHT_WALL, UNDEFINED, WALL
from tracker.inputs import checked_positions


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


CRITERIA = ("random", "lowest")


def partners_of(n: int, contact_keys) -> list[list[int]]:
    """Each disk's contacts in contact codes (walls negative), from sorted contact keys."""
    i, j = key_pairs(n, contact_keys)
    partners: list[list[int]] = [[] for _ in range(n)]
    for a, b in zip(i.tolist(), j.tolist()):
        partners[a].append(b)
        if b >= 0:
            partners[b].append(a)
    return partners


def _support_height(positions, i: int, support: int) -> float:
    """Height of a support for the "lowest" criterion: a disk's centre, a wall's contact point."""
    return float(positions[support][1]) if support >= 0 else float(positions[i][1])


def static_supports(positions, contact_keys, box_width: float, criterion: str, seed: int = 0):
    """n_left, n_right chosen from the static configuration alone (paper Sec. V).

    "random" picks one stabilizing pair per disk at random (numpy Generator seeded with
    `seed`, disks in index order); "lowest" the pair whose two supports have the lowest mean
    height (ties: the first pair in the order left contacts, then right contacts, are listed).
    A disk with no stabilizing pair stays undefined.
    """
    if criterion not in CRITERIA:
        raise ValueError(f"unknown static criterion {criterion!r} (known: {', '.join(CRITERIA)})")
    positions = checked_positions(positions)
    n = len(positions)
    partners = partners_of(n, contact_keys)
    n_left = np.full(n, UNDEFINED, np.int64)
    n_right = np.full(n, UNDEFINED, np.int64)
    rng = np.random.default_rng(seed)
    for i in range(n):
        pairs = stabilizing_pairs(positions, i, sorted(partners[i]), box_width)
        if not pairs:
            continue
        if criterion == "random":
            left, right = pairs[int(rng.integers(len(pairs)))]
        else:
            heights = [_support_height(positions, i, l) + _support_height(positions, i, r) for l, r in pairs]
            left, right = pairs[int(np.argmin(heights))]
        n_left[i], n_right[i] = left, right
    return n_left, n_right


def agreement(static_left, static_right, true_left, true_right) -> dict[str, float]:
    """Precision and recall of static supports and mutual pairs against the dynamic truth.

    Support links are (disk, side, support) for every defined slot; mutual pairs as in
    tracker.arches. Precision: the share of static ones that are true; recall: the share of
    true ones found. NaN where a set is empty.
    """
    def links(left, right):
        out = set()
        for side, arr in ((0, left), (1, right)):
            for i in np.nonzero(np.asarray(arr) != UNDEFINED)[0].tolist():
                out.add((i, side, int(arr[i])))
        return out

    def score(found, truth):
        hit = len(found & truth)
        return (hit / len(found) if found else float("nan"), hit / len(truth) if truth else float("nan"))

    s_links, t_links = links(static_left, static_right), links(true_left, true_right)
    s_pairs = {tuple(p) for p in mutual_pairs(static_left, static_right).tolist()}
    t_pairs = {tuple(p) for p in mutual_pairs(true_left, true_right).tolist()}
    sp, sr = score(s_links, t_links)
    mp, mr = score(s_pairs, t_pairs)
    return {"support_precision": sp, "support_recall": sr, "mutual_precision": mp, "mutual_recall": mr}
