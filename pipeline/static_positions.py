"""`arches static POSITIONS`: arches of a configuration with no history (paper Sec. V).

The contact point of two disks is taken midway between their centres (exact for equal disks).
Positions come from a CSV or parquet file with columns x and y (in any length unit) and,
optionally, diameter (else --diameter, default 1). Measured disks touch with a gap rather than
an overlap, so two disks are in contact when their centre distance is below
(d_i + d_j) / 2 (1 + tolerance); a disk touches a side wall or the base when its gap to it is
below tolerance d_i. Disks whose centres are closer than (d_i + d_j) / 2 (1 - OVERLAP) overlap
more than a measurement error explains and are refused, as are disks outside the box.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from pipeline.recording import run_name
from tracker import arches as A
from tracker.contacts import contact_set, per_disk_counts
from tracker.events import BASE, LEFT_WALL, RIGHT_WALL
from tracker.static import CRITERIA, static_supports

OVERLAP = 0.1  # measured centres may sit a tenth of a diameter too close, not more


class PositionsError(ValueError):
    """A positions file that cannot be analysed (one line)."""


def read_positions(path: Path, diameter: float) -> tuple[np.ndarray, np.ndarray]:
    if not path.is_file():
        raise PositionsError(f"{path}: no such file")
    try:
        with open(path, "rb") as f:  # a file, not a path: pyarrow takes UTF-8 paths only
            table = pq.read_table(f) if path.suffix == ".parquet" else pacsv.read_csv(f)
    except (pa.ArrowInvalid, OSError) as exc:
        reason = str(exc).splitlines()[0]
        if "\ufffd" in reason or not reason.isprintable():  # arrow quotes the row it stopped at: from a binary file, raw bytes
            reason = "it is not text"
        raise PositionsError(f"{path}: not a readable {'parquet' if path.suffix == '.parquet' else 'CSV'} file "
                             f"({reason})") from None
    twice = sorted({c for c in table.column_names if table.column_names.count(c) > 1})
    if twice:  # which of the two is meant cannot be known
        raise PositionsError(f"{path}: the column {twice[0]!r} appears more than once")
    missing = [c for c in ("x", "y") if c not in table.column_names]
    if missing:
        raise PositionsError(f"{path}: missing column {missing[0]!r} (columns: {', '.join(table.column_names)})")
    try:
        xy = np.column_stack([table.column(c).to_numpy(zero_copy_only=False).astype(np.float64) for c in ("x", "y")])
        d = (table.column("diameter").to_numpy(zero_copy_only=False).astype(np.float64)
             if "diameter" in table.column_names else np.full(len(xy), diameter))
    except (ValueError, TypeError, pa.ArrowInvalid):
        raise PositionsError(f"{path}: x, y and diameter must be numbers") from None
    if len(xy) == 0:
        raise PositionsError(f"{path}: no disks")
    bad = ~np.isfinite(xy).all(axis=1) | ~np.isfinite(d)
    if bad.any():
        raise PositionsError(f"{path}: row {int(np.argmax(bad)) + 1} holds a missing or non-finite value")
    if np.any(d <= 0):
        raise PositionsError(f"{path}: row {int(np.argmax(d <= 0)) + 1} has a non-positive diameter")
    return xy, d


def static_contacts(xy: np.ndarray, d: np.ndarray, box_width: float, tolerance: float) -> np.ndarray:
    """Contact keys (tracker.contacts) of a measured configuration; refuses overlaps and escapes."""
    n = len(xy)
    r = d / 2
    # A disk may overlap a wall or the base as far as it may overlap another disk (a simulated
    # bed's own positions do: only tolerance d was allowed, so --tolerance 0 refused them all).
    allowed = max(tolerance, OVERLAP) * d
    out_left = xy[:, 0] - r < -allowed
    out_right = xy[:, 0] + r > box_width + allowed
    below = xy[:, 1] - r < -allowed
    for mask, where in ((out_left, "left of the left wall"), (out_right, "right of the right wall"),
                        (below, "below the base")):
        if mask.any():
            k = int(np.argmax(mask))
            raise PositionsError(f"disk {k} (row {k + 1}) lies {where} (box width {box_width})")
    i_list, j_list = [], []
    order = np.argsort(xy[:, 0], kind="stable")  # a sweep in x finds the close pairs
    reach = (d.max() * (1 + tolerance))
    for a_pos, a in enumerate(order):
        for b in order[a_pos + 1:]:
            if xy[b, 0] - xy[a, 0] > reach:
                break
            dist = float(np.hypot(*(xy[a] - xy[b])))
            mean_d = 0.5 * (d[a] + d[b])
            if dist < mean_d * (1 - OVERLAP):
                raise PositionsError(f"disks {min(a, b)} and {max(a, b)} overlap: centres {dist:.3g} apart, "
                                     f"diameters {mean_d:.3g}")
            if dist < mean_d * (1 + tolerance):
                i_list.append(min(a, b))
                j_list.append(max(a, b))
    for k in range(n):
        if xy[k, 1] - r[k] < tolerance * d[k]:
            i_list.append(k)
            j_list.append(BASE)
        if xy[k, 0] - r[k] < tolerance * d[k]:
            i_list.append(k)
            j_list.append(LEFT_WALL)
        if box_width - xy[k, 0] - r[k] < tolerance * d[k]:
            i_list.append(k)
            j_list.append(RIGHT_WALL)
    return contact_set(n, np.array(i_list, np.int64), np.array(j_list, np.int64))


def analyse(path: Path, box_width: float, tolerance: float, diameter: float, seed: int, out: Path,
            criterion: str = "random") -> dict[str, Path]:
    """The arches table (both criteria) and the particles table (`criterion`) of a configuration."""
    from pipeline.tables import ARCHES, PARTICLES, arch_rows, Rows, write_tables

    xy, d = read_positions(path, diameter)
    keys = static_contacts(xy, d, box_width, tolerance)
    n = len(xy)
    run = run_name(path)
    arches_rows, particle_rows = Rows(ARCHES), Rows(PARTICLES)
    counts = per_disk_counts(n, keys)
    for name in CRITERIA:
        left, right = static_supports(xy, keys, box_width, name, seed=seed)
        arch_list = A.arches(left, right)
        arch_rows(arches_rows, run, 0, 0, float("nan"), name, arch_list, xy[:, 0])
        if name == criterion:
            particle_rows.extend(run=run, bed=0, tap=0, particle=np.arange(n), x=xy[:, 0], y=xy[:, 1],
                                 n_left=left, n_right=right, arch=A.arch_labels(n, arch_list), contacts=counts)
    out.mkdir(parents=True, exist_ok=True)
    return write_tables(out, {"arches": arches_rows.table(), "particles": particle_rows.table()})
