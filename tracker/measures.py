"""Measures of one configuration (DESIGN.md Sec. 4): phi in a bulk band, z, z_support.

Plain numpy: arrays in, numbers out.
"""
import numpy as np

from tracker.inputs import checked_positions, checked_supports
from tracker.events import UNDEFINED

# The bulk band leaves out the layers that order against the base and the rough free surface.
BAND_BOTTOM = 2.0  # band starts this many d above the base
BAND_TOP = 3.0  # and ends this many d below the top of the highest disk


def band(y: np.ndarray, diameter: float = 1.0) -> tuple[float, float]:
    """The bulk band [2 d, top - 3 d], top = highest disk centre + d/2 (empty if the bed is thin)."""
    top = float(np.max(y)) + 0.5 * diameter
    return BAND_BOTTOM * diameter, max(BAND_BOTTOM * diameter, top - BAND_TOP * diameter)


def disk_area_between(y: np.ndarray, radius: float, lo: float, hi: float) -> np.ndarray:
    """Exact area of each disk (centre height y) that lies between the lines y = lo and y = hi."""
    def below(h):  # area of the disk below the line y = h
        u = np.clip((h - y) / radius, -1.0, 1.0)
        return radius**2 * (np.arccos(-u) + u * np.sqrt(1.0 - u * u))
    return below(hi) - below(lo)


def packing_fraction(positions: np.ndarray, box_width: float, diameter: float = 1.0) -> float:
    """phi: disk area inside the bulk band over the band's area (disks clipped exactly)."""
    positions = checked_positions(positions)
    lo, hi = band(positions[:, 1], diameter)
    if hi <= lo:
        return float("nan")
    area = disk_area_between(positions[:, 1], 0.5 * diameter, lo, hi).sum()
    return float(area / (box_width * (hi - lo)))


def coordination(n_particles: int, i: np.ndarray, j: np.ndarray) -> float:
    """z: contacts per disk; a disk-disk contact counts for both disks, a wall contact once."""
    return float((len(i) + np.count_nonzero(np.asarray(j) >= 0)) / n_particles)


def supported_disks(n_left, n_right) -> int:
    """Disks with both supports defined (a disk, a wall or the base): settled ones, Sec. III."""
    return int(np.count_nonzero((np.asarray(n_left) != UNDEFINED) & (np.asarray(n_right) != UNDEFINED)))


def undefined_slots(n_left, n_right) -> int:
    """Support slots n_left, n_right still UNDEFINED, over all disks."""
    return int(np.count_nonzero(np.asarray(n_left) == UNDEFINED) + np.count_nonzero(np.asarray(n_right) == UNDEFINED))


def z_support(n_left, n_right, n_mutual: int) -> float:
    """2 (R - M) / N: R defined support slots (a disk, wall or base), M mutually stable pairs."""
    n_left, n_right = checked_supports(n_left, n_right)
    n = len(n_left)
    if n == 0:
        raise ValueError("z_support of a bed without disks")
    defined = 2 * n - undefined_slots(n_left, n_right)
    return 2.0 * (defined - n_mutual) / n


def z_support_eq1(n_of_s) -> float:
    """The paper's Eq. (1): 2 (1 + sum_s n(s) / N), with n(1) the disks in no arch."""
    n_of_s = np.asarray(n_of_s)
    n = int(np.sum(np.arange(len(n_of_s)) * n_of_s))
    return 2.0 * (1.0 + n_of_s.sum() / n)
