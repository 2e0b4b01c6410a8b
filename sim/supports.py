"""The paper's online support protocol, cases (a)-(e) of Sec. III, as numba kernels.

Each disk i carries n_left[i], n_right[i]: the index of its left/right supporting disk, WALL
(-1) for a side wall or the base, UNDEFINED (-2) when it has none. After every position update
`update_supports` applies the protocol to every disk and repeats it, disk by disk, until nothing
changes (a disk's update depends only on its own supports and the geometry, so iterating each
disk to its own fixed point is the same as iterating the whole array).

Geometry (DESIGN.md Sec. 3), in the box's frame whatever the direction of gravity (a tilted
scene is for single-disk tests; pipeline.protocols refuses an experiment with one): j is right
of i when x_j > x_i, left when x_j < x_i (a disk exactly above or below is on neither side);
below when y_j < y_i. The right wall is right, the
left wall left, the base neither. The contact point with a disk is the middle of the overlap
(for equal disks, the midpoint of the centres); with a side wall, the point on the wall at the
height of i. i is above its contact chord when its centre lies strictly above the segment that
joins its left and right contact points. Contact means strictly positive overlap, computed
exactly as the force loop computes it.

Where the paper leaves a choice open, these deterministic rules apply:
- (c1) and (e2) take, among all qualifying contacts, the one with the lowest contact point;
  a tie goes to the lower index, and a side wall (contact point at the height of i) counts as
  a disk of index -1.
- (b4) when both supports ended up on one side, the lower one (smaller y) is kept on that
  side; when both are on the wrong side, the right support is handled first.
- (b5) the higher support is dropped; on equal heights the left one.
- (c0) a disk with one support that touches the base becomes base-supported
  (n_left = n_right = WALL): "a particle in contact with the base is stable per se", which
  the paper applies in case (e1) only.
- (e) "falling" means a negative vertical velocity relative to the box.
- A support on neither side (x_j == x_i exactly) is dropped where the paper moves it to
  the other side, so the iteration cannot oscillate.
"""
import math

import numpy as np

from sim.jit import helper, kernel

from tracker.events import SIDE_LEFT, SIDE_RIGHT, UNDEFINED, WALL

MAX_PASSES = 8  # the protocol reaches its fixed point in at most 4 passes (0 -> 1 -> 2 supports)


@helper
def _touching(pos, i, j, side, radius, width):
    """Overlap > 0 between disk i and partner j (a disk, or WALL on `side`: -1 left, +1 right)."""
    if j >= 0:
        dx = pos[i, 0] - pos[j, 0]
        dy = pos[i, 1] - pos[j, 1]
        d = 2.0 * radius
        return dx * dx + dy * dy < d * d
    if side < 0:
        return radius - pos[i, 0] > 0.0
    return radius - (width - pos[i, 0]) > 0.0


@helper
def _on_base(pos, i, box_y, radius):
    return radius - (pos[i, 1] - box_y) > 0.0


@helper
def _side(pos, i, j):
    """+1 if disk j is right of disk i, -1 if left, 0 if exactly above or below."""
    if pos[j, 0] > pos[i, 0]:
        return 1
    if pos[j, 0] < pos[i, 0]:
        return -1
    return 0


@helper
def _contact_point(pos, i, j, side, width):
    """Contact point of i with disk j (middle of the overlap) or with the wall on `side`."""
    if j >= 0:
        return 0.5 * (pos[i, 0] + pos[j, 0]), 0.5 * (pos[i, 1] + pos[j, 1])
    if side < 0:
        return 0.0, pos[i, 1]
    return width, pos[i, 1]


@helper
def _above_chord(pos, i, left, right, width):
    """True when the centre of i lies strictly above the chord of its two contact points."""
    xl, yl = _contact_point(pos, i, left, -1, width)
    xr, yr = _contact_point(pos, i, right, 1, width)
    # y_i > yl + (yr - yl) (x_i - xl) / (xr - xl), with xr > xl (one point on each side).
    return (pos[i, 1] - yl) * (xr - xl) > (yr - yl) * (pos[i, 0] - xl)


@helper
def _lower(pos, a, b):
    """Of two disks, the one with the smaller y (a on a tie)."""
    return b if pos[b, 1] < pos[a, 1] else a


@helper
def _second_qualifies(pos, i, j, first, side, cfx, cfy, d2):
    """Whether partner j of i, on `side`, holds i up with `first` (contact point cfx, cfy) on
    the other side: _side, _touching and _above_chord written out so that they evaluate without
    a branch (this runs every step for every disk held by one support)."""
    xi = pos[i, 0]
    yi = pos[i, 1]
    xj = pos[np.uint64(j), 0]
    yj = pos[np.uint64(j), 1]
    cjx = 0.5 * (xi + xj)
    cjy = 0.5 * (yi + yj)
    if side < 0:  # j on the left, first on the right: _above_chord(i, j, first)
        ok = (xj < xi) & ((yi - cjy) * (cfx - cjx) > (cfy - cjy) * (xi - cjx))
    else:  # first on the left, j on the right: _above_chord(i, first, j)
        ok = (xj > xi) & ((yi - cfy) * (cjx - cfx) > (cjy - cfy) * (xi - cfx))
    return ok & ((xi - xj) * (xi - xj) + (yi - yj) * (yi - yj) < d2) & (j != first)


@helper
def _wall_second(pos, i, first, side, radius, width):
    """Whether the side wall on `side` holds i up with `first` on the other side."""
    if not _touching(pos, i, WALL, side, radius, width):
        return False
    return _above_chord(pos, i, WALL, first, width) if side < 0 else _above_chord(pos, i, first, WALL, width)


@helper
def _find_second(pos, i, first, side, full_start, full_j, radius, width):
    """(c1): the contact on `side` of i that, with `first` on the other side, holds i up.

    Lowest contact point wins; UNDEFINED if there is none.
    """
    best = UNDEFINED
    best_y = math.inf
    if _wall_second(pos, i, first, side, radius, width):
        best = WALL
        best_y = pos[i, 1]
    d = 2.0 * radius
    cfx = 0.5 * (pos[i, 0] + pos[first, 0])  # the first support's contact point
    cfy = 0.5 * (pos[i, 1] + pos[first, 1])
    for k in range(np.uint64(full_start[i]), np.uint64(full_start[i + 1])):  # unsigned: see sim.step
        j = full_j[k]
        if _second_qualifies(pos, i, j, first, side, cfx, cfy, d * d):
            y = 0.5 * (pos[i, 1] + pos[j, 1])
            if y < best_y or (y == best_y and j < best):
                best = j
                best_y = y
    return best


@helper
def protocol_pass(pos, vel, i, left, right, full_start, full_j, box_y, box_v, radius, width):
    """One application of the paper's cases (a)-(e) to disk i; returns the new (left, right)."""
    if left == WALL and right == WALL:  # (a) resting on the base
        if _on_base(pos, i, box_y, radius):
            return left, right
        return UNDEFINED, UNDEFINED

    if left >= 0 and right >= 0:  # (b) two supporting disks
        cl = _touching(pos, i, left, 0, radius, width)
        cr = _touching(pos, i, right, 0, radius, width)
        if cl and cr:
            if _side(pos, i, right) != 1:  # (b4)
                return _lower(pos, left, right), UNDEFINED
            if _side(pos, i, left) != -1:  # (b4)
                return UNDEFINED, _lower(pos, left, right)
            if _above_chord(pos, i, left, right, width):  # (b1)
                return left, right
            if pos[left, 1] >= pos[right, 1]:  # (b5) drop the higher support
                return UNDEFINED, right
            return left, UNDEFINED
        if not cl and not cr:  # (b2)
            return UNDEFINED, UNDEFINED
        if cl:  # (b3) the right support was lost
            keep = _side(pos, i, left) == -1 and pos[left, 1] < pos[i, 1]
            return (left if keep else UNDEFINED), UNDEFINED
        keep = _side(pos, i, right) == 1 and pos[right, 1] < pos[i, 1]
        return UNDEFINED, (right if keep else UNDEFINED)

    if (right == WALL and left >= 0) or (left == WALL and right >= 0):  # (d) a wall and a disk
        side = 1 if right == WALL else -1  # the wall's side
        disk = left if right == WALL else right
        cw = _touching(pos, i, WALL, side, radius, width)
        cd = _touching(pos, i, disk, 0, radius, width)
        if cw and cd:
            if _side(pos, i, disk) != -side:  # (d4) the disk moved to the wall's side
                return (UNDEFINED, disk) if side == 1 else (disk, UNDEFINED)
            ok = _above_chord(pos, i, disk, WALL, width) if side == 1 else _above_chord(pos, i, WALL, disk, width)
            if ok:  # (d1)
                return left, right
            return UNDEFINED, UNDEFINED  # (d5)
        if not cd:  # (d2), or (d3) with only the wall left: a wall never supports alone
            return UNDEFINED, UNDEFINED
        keep = _side(pos, i, disk) == -side and pos[disk, 1] < pos[i, 1]  # (d3) the wall was lost
        if not keep:
            return UNDEFINED, UNDEFINED
        return (disk, UNDEFINED) if side == 1 else (UNDEFINED, disk)

    if left >= 0 or right >= 0:  # (c) one supporting disk; (c0) see the module docstring
        first = left if left >= 0 else right
        side = -1 if left >= 0 else 1  # where the first support should be
        if not _touching(pos, i, first, 0, radius, width):  # (c3)
            return UNDEFINED, UNDEFINED
        if _on_base(pos, i, box_y, radius):  # (c0)
            return WALL, WALL
        s = _side(pos, i, first)
        if s != side:  # (c2) it moved to the other side (dropped if on neither)
            if s == 0:
                return UNDEFINED, UNDEFINED
            return (UNDEFINED, first) if side == -1 else (first, UNDEFINED)
        second = _find_second(pos, i, first, -side, full_start, full_j, radius, width)  # (c1)
        return (first, second) if side == -1 else (second, first)

    if left == WALL or right == WALL:  # a wall left alone: never a first support
        return UNDEFINED, UNDEFINED

    # (e) in the air: only a falling disk can find a first support
    if vel[i, 1] - box_v >= 0.0:
        return left, right
    if _on_base(pos, i, box_y, radius):  # (e1)
        return WALL, WALL
    best = UNDEFINED
    best_y = math.inf
    for k in range(full_start[i], full_start[i + 1]):  # (e2) the lowest contact below i
        j = full_j[k]
        if pos[j, 1] >= pos[i, 1] or _side(pos, i, j) == 0 or not _touching(pos, i, j, 0, radius, width):
            continue
        y = 0.5 * (pos[i, 1] + pos[j, 1])
        if y < best_y or (y == best_y and j < best):
            best = j
            best_y = y
    if best == UNDEFINED:
        return left, right
    return (best, UNDEFINED) if _side(pos, i, best) == -1 else (UNDEFINED, best)


@helper
def _wall_and_disk_kept(pos, i, left, right, radius, width, d2):
    """True when protocol_pass would keep a wall and a disk, (d1): the fast path of update_supports.

    False means only "look closer": the state may still be kept (left == WALL, right == UNDEFINED
    goes this way too and is always False here).
    """
    side = 1 if right == WALL else -1  # the wall's side
    disk = left if right == WALL else right
    if disk < 0:
        return False
    xi = pos[i, 0]
    xd = pos[np.uint64(disk), 0]
    yd = pos[np.uint64(disk), 1]
    dx = xi - xd
    dy = pos[i, 1] - yd
    touching = dx * dx + dy * dy < d2
    if side < 0:
        return (touching & (radius - xi > 0.0) & (xd > xi)) and _above_chord(pos, i, WALL, disk, width)
    return (touching & (radius - (width - xi) > 0.0) & (xd < xi)) and _above_chord(pos, i, disk, WALL, width)


@helper
def _one_support_kept(pos, i, left, right, full_start, full_j, box_y, radius, width, d2):
    """True when protocol_pass would keep one supporting disk, (c1) finding no second: the fast
    path of update_supports, case (c) without its dispatch and with no search for the lowest."""
    first = left if left >= 0 else right
    side = -1 if left >= 0 else 1  # where the first support should be
    xi = pos[i, 0]
    yi = pos[i, 1]
    xf = pos[np.uint64(first), 0]
    yf = pos[np.uint64(first), 1]
    on_side = (xf < xi) if side < 0 else (xf > xi)
    touching = (xi - xf) * (xi - xf) + (yi - yf) * (yi - yf) < d2
    if not (touching & on_side) or radius - (yi - box_y) > 0.0:
        return False
    if _wall_second(pos, i, first, -side, radius, width):
        return False
    cfx = 0.5 * (xi + xf)
    cfy = 0.5 * (yi + yf)
    found = False
    for k in range(np.uint64(full_start[i]), np.uint64(full_start[i + 1])):  # unsigned: see sim.step
        found |= _second_qualifies(pos, i, full_j[k], first, -side, cfx, cfy, d2)
    return not found


@helper
def _emit(events, n_ev, step, i, side, old, new):
    events[n_ev, 0] = step
    events[n_ev, 1] = i
    events[n_ev, 2] = side
    events[n_ev, 3] = old
    events[n_ev, 4] = new
    return n_ev + 1


@helper
def update_supports(pos, vel, n_left, n_right, full_start, full_j, box_y, box_v, radius, width,
                    step, record, events, n_ev, n_touch):
    """Apply the protocol to every disk until nothing changes; write one event per changed side.

    n_touch holds each disk's number of contacts: a disk in the air (case e) that touches
    nothing cannot find a support, so it is skipped without looking at its neighbours.
    Returns (events written so far, disks changed, disks that hit MAX_PASSES).
    """
    changed = 0
    stuck = 0
    d2 = 4.0 * radius * radius
    for i in range(pos.shape[0]):
        u = np.uint64(i)  # unsigned indices skip numba's negative-index wraparound (sim.step)
        old_l = n_left[u]
        old_r = n_right[u]
        xi = pos[u, 0]
        yi = pos[u, 1]
        # Fast paths for the common settled states, (b1) and (a), evaluated without branches
        # inside; they give exactly what protocol_pass gives for those states.
        if old_l >= 0 and old_r >= 0:
            xl = pos[np.uint64(old_l), 0]
            yl = pos[np.uint64(old_l), 1]
            xr = pos[np.uint64(old_r), 0]
            yr = pos[np.uint64(old_r), 1]
            in_contact = (((xi - xl) * (xi - xl) + (yi - yl) * (yi - yl) < d2)
                          & ((xi - xr) * (xi - xr) + (yi - yr) * (yi - yr) < d2))
            sides = (xr > xi) & (xl < xi)
            cxl = 0.5 * (xi + xl)
            cyl = 0.5 * (yi + yl)
            above = (yi - cyl) * (0.5 * (xi + xr) - cxl) > (0.5 * (yi + yr) - cyl) * (xi - cxl)
            if in_contact & sides & above:
                continue
        elif old_l == WALL and old_r == WALL:
            if radius - (yi - box_y) > 0.0:
                continue
        elif old_l == UNDEFINED and old_r == UNDEFINED:
            if n_touch[u] == 0:
                continue
        elif old_l == WALL or old_r == WALL:
            if _wall_and_disk_kept(pos, u, old_l, old_r, radius, width, d2):
                continue
        elif _one_support_kept(pos, u, old_l, old_r, full_start, full_j, box_y, radius, width, d2):
            continue
        left = old_l
        right = old_r
        settled = False
        for _ in range(MAX_PASSES):
            new_l, new_r = protocol_pass(pos, vel, i, left, right, full_start, full_j, box_y, box_v, radius, width)
            if new_l == left and new_r == right:
                settled = True
                break
            left = new_l
            right = new_r
        if not settled:
            stuck += 1
        if left != old_l or right != old_r:
            changed += 1
            n_left[i] = left
            n_right[i] = right
            if record:
                if left != old_l:
                    n_ev = _emit(events, n_ev, step, i, SIDE_LEFT, old_l, left)
                if right != old_r:
                    n_ev = _emit(events, n_ev, step, i, SIDE_RIGHT, old_r, right)
    return n_ev, changed, stuck


@kernel
def full_rows(n, nbr_start, nbr_j, full_start, full_j):
    """Both directions of the half pair list: full_j[full_start[i]:full_start[i+1]] are i's partners."""
    m = nbr_start[n]
    for i in range(n + 1):
        full_start[i] = 0
    for i in range(n):
        for k in range(nbr_start[i], nbr_start[i + 1]):
            full_start[i + 1] += 1
            full_start[nbr_j[k] + 1] += 1
    for i in range(n):
        full_start[i + 1] += full_start[i]
    fill = full_start[:n].copy()
    for i in range(n):
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            full_j[fill[i]] = j
            fill[i] += 1
            full_j[fill[j]] = i
            fill[j] += 1
    return 2 * m
