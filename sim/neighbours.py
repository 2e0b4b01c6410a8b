"""Neighbour search: a Verlet list with skin, built from a cell list, that keeps contact springs.

The list holds each pair (i, j), i < j, whose centres were closer than d + skin when it was
built, and every pair that touched at the last step, sorted by i then j (CSR rows). The time step (sim.step) rebuilds it at the positions a
step's forces are about to see whenever some disk would otherwise be more than skin / 2 from
where the list was built, so no pair that touches is ever missing, whatever the skin, and a
pair that does not touch adds nothing: every skin gives the same trajectory bit for bit.
Rebuilding merges the old and new sorted rows, so every pair that stays in the list keeps its
tangential spring and its touching flag. The skin only changes speed (`arches bench --only
sim`, docs/benchmarks.md).
"""
import numpy as np
from sim.jit import kernel


@kernel
def build_pairs(pos, cutoff, width, old_start, old_j, old_zeta, old_touch,
                new_start, new_j, new_zeta, new_touch):
    """Fill new_* with the pairs closer than cutoff and the old list's touching ones; return
    their count, or -1 if new_j is full."""
    n = pos.shape[0]
    ymin = pos[0, 1]
    ymax = pos[0, 1]
    for i in range(n):
        ymin = min(ymin, pos[i, 1])
        ymax = max(ymax, pos[i, 1])
    nx = max(1, int(width / cutoff))
    ny = max(1, int((ymax - ymin) / cutoff))
    # A bed blown far apart would need a huge grid; taller cells keep memory bounded instead.
    ny = min(ny, max(1, (4 * n + 64) // nx))
    cell_w = width / nx
    cell_h = max((ymax - ymin) / ny, cutoff)
    cell = np.empty(n, np.int64)
    count = np.zeros(nx * ny + 1, np.int64)
    for i in range(n):
        cx = min(max(int(pos[i, 0] / cell_w), 0), nx - 1)
        cy = min(max(int((pos[i, 1] - ymin) / cell_h), 0), ny - 1)
        cell[i] = cx * ny + cy
        count[cell[i] + 1] += 1
    for c in range(nx * ny):
        count[c + 1] += count[c]
    order = np.empty(n, np.int64)
    fill = count[:-1].copy()
    for i in range(n):
        order[fill[cell[i]]] = i
        fill[cell[i]] += 1

    cut2 = cutoff * cutoff
    cap = new_j.shape[0]
    m = 0
    for i in range(n):
        new_start[i] = m
        xi = pos[i, 0]
        yi = pos[i, 1]
        cx = cell[i] // ny
        cy = cell[i] % ny
        for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
            for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
                c = gx * ny + gy
                # Unsigned indices skip numba's negative-index wraparound (see sim.step).
                for k in range(np.uint64(count[c]), np.uint64(count[c + 1])):
                    j = order[k]
                    if j <= i:
                        continue
                    dx = xi - pos[np.uint64(j), 0]
                    dy = yi - pos[np.uint64(j), 1]
                    if dx * dx + dy * dy < cut2:
                        if m >= cap:
                            return -1
                        new_j[m] = j
                        m += 1
        lo = new_start[i]
        # A pair that touched at the last force evaluation stays listed even beyond the cutoff,
        # so that the force loop sees it end and writes its close event: only a skin shorter
        # than what a pair separates by in one step gets here.
        for a in range(old_start[i], old_start[i + 1]):
            if old_touch[a] != 0:
                listed = False
                for b in range(lo, m):
                    listed |= new_j[b] == old_j[a]
                if not listed:
                    if m >= cap:
                        return -1
                    new_j[m] = old_j[a]
                    m += 1
        # Rows are short (about 3 pairs in a dense bed): insertion sort beats anything else.
        for a in range(lo + 1, m):
            v = new_j[a]
            b = a - 1
            while b >= lo and new_j[b] > v:
                new_j[b + 1] = new_j[b]
                b -= 1
            new_j[b + 1] = v
        # Carry springs over from the old row of i (both rows sorted by j).
        a = old_start[i]
        a_end = old_start[i + 1]
        for b in range(lo, m):
            while a < a_end and old_j[a] < new_j[b]:
                a += 1
            if a < a_end and old_j[a] == new_j[b]:
                new_zeta[b] = old_zeta[a]
                new_touch[b] = old_touch[a]
            else:
                new_zeta[b] = 0.0
                new_touch[b] = 0
    new_start[n] = m
    return m
