"""Initial bed: disks at random without overlap, Gaussian velocities, all from one seed (Sec. IV)."""
import numpy as np
from sim.jit import kernel

from sim.errors import ConfigError

# Random sequential addition below the 0.5 fill fraction the scene allows needs a few
# candidates per disk; this many per disk means the region is effectively full.
MAX_CANDIDATES_PER_DISK = 2000
# Width (in d) of the columns that number the disks: about a neighbour-list cell, and fixed, so
# that a scene's skin does not renumber its bed.
COLUMN_WIDTH = 1.2


@kernel
def _accept(candidates, placed, n_placed, grid, cell_w, cell_h, diameter):
    """Add candidates that overlap no placed disk; grid cells are at least d wide and tall."""
    d2 = diameter * diameter
    nx, ny, slots = grid.shape
    n_target = placed.shape[0]
    for c in range(candidates.shape[0]):
        if n_placed == n_target:
            return n_placed, c
        x = candidates[c, 0]
        y = candidates[c, 1]
        cx = min(int(x / cell_w), nx - 1)
        cy = min(int(y / cell_h), ny - 1)
        free = True
        for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
            for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
                for s in range(slots):
                    k = grid[gx, gy, s]
                    if k < 0:
                        break
                    dx = x - placed[k, 0]
                    dy = y - placed[k, 1]
                    if dx * dx + dy * dy <= d2:
                        free = False
        if free:
            for s in range(slots):
                if grid[cx, cy, s] < 0:
                    grid[cx, cy, s] = n_placed
                    break
            placed[n_placed, 0] = x
            placed[n_placed, 1] = y
            n_placed += 1
    return n_placed, candidates.shape[0]


def random_bed(scene, seed: int):
    """Positions (N, 2) uniform in the fill region without overlap, velocities (N, 2) Gaussian.

    The disks are numbered column by column (COLUMN_WIDTH wide), bottom to top within a
    column, so that a disk's neighbours sit near it in memory. A deposit keeps much of that
    order, and a large bed runs faster for it (`arches bench --only growth`)."""
    rng = np.random.default_rng(seed)
    n, r = scene.n_particles, scene.radius
    velocities = rng.normal(0.0, scene.velocity_std, size=(n, 2)) if scene.velocity_std > 0 else np.zeros((n, 2))
    nx = max(1, int(scene.box_width / scene.diameter))
    ny = max(1, int(scene.fill_height / scene.diameter))
    # A cell is narrower and lower than 2 d: centres at least d apart fit in it 8 at most (9 need
    # a square of side 2 d; 8 fit from side 1.93 d), so 8 slots always suffice.
    grid = np.full((nx, ny, 8), -1, np.int64)
    placed = np.zeros((n, 2))
    n_placed, tried = 0, 0
    low, high = np.array([r, r]), np.array([scene.box_width - r, scene.fill_height - r])
    while n_placed < n:
        if tried > MAX_CANDIDATES_PER_DISK * n:
            raise ConfigError(
                f"placed only {n_placed} of {n} disks without overlap in the fill region; raise scene.fill_height"
            )
        candidates = rng.uniform(low, high, size=(4 * n, 2))
        n_placed, used = _accept(
            candidates, placed, n_placed, grid, scene.box_width / nx, scene.fill_height / ny, scene.diameter
        )
        tried += used
    column = np.floor(placed[:, 0] / (COLUMN_WIDTH * scene.diameter))
    return placed[np.lexsort((placed[:, 1], column))], velocities
