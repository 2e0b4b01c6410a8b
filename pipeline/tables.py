"""Parquet tables of a recording (DESIGN.md Sec. 8, a contract): runs, taps, arches, particles,
and static_quality. Built from the logs alone by replay; written to RECORDING/tables/.

Definitions:
- runs: one row per bed: its seed, kind, the scene's parameters, the taps' omega, and the parent
  log and tap a constant-Gamma run starts from ("" and -1 for the others).
- taps: one row per saved configuration: phase (deposit/up/down/start/constant), cycle, branch
  (deposit/irreversible/reversible/constant), gamma, amplitude, settled, settle_steps (steps
  the tap took), time, phi (bulk band, tracker.measures), z, z_support, z_support_eq1, n_arches
  (arches of two or more disks), arches_per_disk = n_arches / N, mean_arch_size (over those
  arches), ke (kinetic energy per disk of the saved frame, m g d).
- arches: one row per arch of two or more disks and per criterion (dynamic: the supports the
  simulation tracked; random, lowest: the static criteria of Sec. V): size, span =
  |x_right - x_left|, x_left, x_right and the members from left to right.
- particles: one row per disk per saved configuration: x, y (box rest frame, the very step
  whose supports the row shows), n_left, n_right (-1 wall or base, -2 undefined), arch (index in
  the arches table of that configuration, dynamic criterion; -1 if none) and contacts (that
  disk's contacts, walls and base included: their mean is z).
- static_quality: per configuration and static criterion, precision and recall of the support
  links and of the mutually stable pairs against the dynamic truth.
"""
from __future__ import annotations

import dataclasses
import os
import zlib
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline import recording
from pipeline.protocols import Protocol
from pipeline.replay import replay_log
from tracker.reducer import TrackerState
from tracker import arches as A
from tracker.contacts import per_disk_counts
from tracker.measures import packing_fraction, z_support, z_support_eq1
from sim import Scene
from sim.scene import disk_inertia
from tracker.static import CRITERIA, agreement, static_supports

RUNS = pa.schema([
    ("run", pa.string()), ("bed", pa.int32()), ("seed", pa.int64()), ("kind", pa.string()),
    ("n_particles", pa.int32()), ("box_width", pa.float64()), ("diameter", pa.float64()), ("mass", pa.float64()),
    ("gravity", pa.float64()), ("mu", pa.float64()), ("k_n", pa.float64()), ("gamma_n", pa.float64()),
    ("k_s", pa.float64()), ("gamma_s", pa.float64()), ("dt", pa.float64()), ("program_version", pa.string()),
    ("tilt_degrees", pa.float64()), ("rotation", pa.bool_()), ("dashpot_velocity", pa.string()),
    ("omega", pa.float64()), ("start_log", pa.string()), ("start_tap", pa.int32())])
TAPS = pa.schema([
    ("run", pa.string()), ("bed", pa.int32()), ("tap", pa.int32()), ("phase", pa.string()), ("cycle", pa.int32()),
    ("branch", pa.string()), ("gamma", pa.float64()), ("amplitude", pa.float64()), ("settled", pa.bool_()),
    ("settle_steps", pa.int64()), ("time", pa.float64()), ("phi", pa.float64()), ("z", pa.float64()),
    ("z_support", pa.float64()), ("z_support_eq1", pa.float64()), ("n_arches", pa.int32()),
    ("arches_per_disk", pa.float64()), ("mean_arch_size", pa.float64()), ("ke", pa.float64())])
ARCHES = pa.schema([
    ("run", pa.string()), ("bed", pa.int32()), ("tap", pa.int32()), ("gamma", pa.float64()),
    ("criterion", pa.string()), ("arch", pa.int32()), ("size", pa.int32()), ("span", pa.float64()),
    ("x_left", pa.float64()), ("x_right", pa.float64()), ("members", pa.list_(pa.int32()))])
PARTICLES = pa.schema([
    ("run", pa.string()), ("bed", pa.int32()), ("tap", pa.int32()), ("particle", pa.int32()),
    ("x", pa.float64()), ("y", pa.float64()), ("n_left", pa.int32()), ("n_right", pa.int32()),
    ("arch", pa.int32()), ("contacts", pa.int32())])
STATIC_QUALITY = pa.schema([
    ("run", pa.string()), ("bed", pa.int32()), ("tap", pa.int32()), ("gamma", pa.float64()),
    ("criterion", pa.string()), ("support_precision", pa.float64()), ("support_recall", pa.float64()),
    ("mutual_precision", pa.float64()), ("mutual_recall", pa.float64())])
SCHEMAS = {"runs": RUNS, "taps": TAPS, "arches": ARCHES, "particles": PARTICLES, "static_quality": STATIC_QUALITY}


def static_seed(seed: int, bed: int, tap: int) -> int:
    """The "random" criterion's seed for one configuration: reproducible, distinct per tap."""
    return zlib.crc32(f"{seed}/{bed}/{tap}".encode())


class Rows:
    """A table's rows gathered column by column, then made an arrow table of its schema."""

    def __init__(self, schema: pa.Schema):
        self.schema = schema
        self.columns = {name: [] for name in schema.names}

    def add(self, **values) -> None:
        for name in self.schema.names:
            self.columns[name].append(values[name])

    def extend(self, **columns) -> None:
        for name in self.schema.names:
            value = columns[name]
            self.columns[name].extend(value if isinstance(value, (list, np.ndarray)) else [value] * len(columns["particle"]))

    def table(self) -> pa.Table:
        return pa.table({n: pa.array(v, type=self.schema.field(n).type) for n, v in self.columns.items()},
                        schema=self.schema)


def arch_rows(rows: Rows, run, bed, tap, gamma, criterion, arch_list, x) -> None:
    """One arches-table row per arch of a configuration (members left to right, x their centres)."""
    for k, members in enumerate(arch_list):
        xl, xr = float(x[members[0]]), float(x[members[-1]])
        rows.add(run=run, bed=bed, tap=tap, gamma=gamma, criterion=criterion, arch=k, size=len(members),
                 span=abs(xr - xl), x_left=xl, x_right=xr, members=[int(m) for m in members])


_SCENE_DEFAULTS = {f.name: f.default for f in dataclasses.fields(Scene)}
_OMEGA_DEFAULT = next(f.default for f in dataclasses.fields(Protocol) if f.name == "omega")
_RUN_SCENE_KEYS = [name for name in RUNS.names if name in _SCENE_DEFAULTS and name != "seed"]


def tap_measures(state: TrackerState, frame: dict, scene: dict, arch_list: list[np.ndarray]) -> dict:
    """The taps table's measures of one saved configuration (DESIGN.md Sec. 4 and 8): its supports
    and contacts (state), positions and velocities (frame), its arches (tracker.arches.arches)."""
    n = len(state.n_left)
    sizes = [len(a) for a in arch_list]
    mass, diameter = scene["mass"], scene["diameter"]
    ke = 0.5 * mass * float(np.sum(frame["vx"] ** 2 + frame["vy"] ** 2)) \
        + 0.5 * disk_inertia(mass, diameter) * float(np.sum(frame["omega"] ** 2))
    return dict(
        phi=packing_fraction(np.column_stack([frame["x"], frame["y"]]), scene["box_width"], diameter),
        z=float(per_disk_counts(n, state.contacts).sum() / n),
        z_support=z_support(state.n_left, state.n_right, len(A.mutual_pairs(state.n_left, state.n_right))),
        z_support_eq1=z_support_eq1(A.size_distribution(n, arch_list)), n_arches=len(arch_list),
        arches_per_disk=len(arch_list) / n, mean_arch_size=float(np.mean(sizes)) if sizes else float("nan"), ke=ke / n)


def recording_tables(folder: Path, static: bool = True) -> dict[str, pa.Table]:
    """Every table of the recording in `folder` (or of one log file)."""
    folder = Path(folder)
    run = recording.run_name(folder)
    rows = {name: Rows(schema) for name, schema in SCHEMAS.items()}
    for log in recording.logs(folder):
        result = replay_log(log, keep_frames=True)
        info = result.run
        # A log written before a key existed ran its default.
        scene = {**_SCENE_DEFAULTS, **info["scene"]}
        bed = int(info.get("bed", 0))
        n = int(scene["n_particles"])
        start = info.get("start", {"log": "", "tap": -1})
        rows["runs"].add(run=run, bed=bed, seed=int(info["seed"]), kind=info.get("kind", "deposit"),
                         program_version=info["program_version"],
                         omega=info["protocol"].get("omega", _OMEGA_DEFAULT), start_log=start["log"],
                         start_tap=start["tap"], **{key: scene[key] for key in _RUN_SCENE_KEYS})
        for t in result.taps:
            if t.frame is None:
                continue  # the log was cut between this tap's /taps message and its frame
            s = t.state
            x, y = t.frame["x"], t.frame["y"]
            positions = np.column_stack([x, y])
            arch_list = A.arches(s.n_left, s.n_right)
            counts = per_disk_counts(n, s.contacts)
            rows["taps"].add(
                run=run, bed=bed, tap=t.tap, phase=t.phase, cycle=t.cycle, branch=t.branch, gamma=t.gamma,
                amplitude=t.info.get("amplitude", 0.0), settled=t.settled, settle_steps=t.info.get("settle_steps", 0),
                time=t.info.get("time", 0.0), **tap_measures(s, t.frame, scene, arch_list))
            arch_rows(rows["arches"], run, bed, t.tap, t.gamma, "dynamic", arch_list, x)
            rows["particles"].extend(
                run=run, bed=bed, tap=t.tap, particle=np.arange(n), x=x, y=y, n_left=s.n_left, n_right=s.n_right,
                arch=A.arch_labels(n, arch_list), contacts=counts)
            if static:
                for criterion in CRITERIA:
                    left, right = static_supports(positions, s.contacts, scene["box_width"], criterion,
                                                  seed=static_seed(int(info["seed"]), bed, t.tap))
                    arch_rows(rows["arches"], run, bed, t.tap, t.gamma, criterion, A.arches(left, right), x)
                    rows["static_quality"].add(run=run, bed=bed, tap=t.tap, gamma=t.gamma, criterion=criterion,
                                               **agreement(left, right, s.n_left, s.n_right))
    return {name: r.table() for name, r in rows.items()}


def tables_folder(path: Path) -> Path:
    """Where the tables of a recording folder (FOLDER/tables) or of one log (LOG/tables) go."""
    return Path(path) / "tables" if Path(path).is_dir() else Path(path).with_suffix("") / "tables"


def write_tables(folder: Path, tables: dict[str, pa.Table]) -> dict[str, Path]:
    """Write each table to folder/tables/NAME.parquet, replacing (never adding to) old ones: all
    are written first, so that a failure (a full disk) leaves the old set, not a mix."""
    out = tables_folder(folder)
    made = [d for d in (out, *out.parents) if not d.exists()]  # deepest first: removed again on a failure
    out.mkdir(parents=True, exist_ok=True)
    paths = {name: out / f"{name}.parquet" for name in tables}
    tmps = {name: path.with_suffix(".parquet.tmp") for name, path in paths.items()}
    try:
        for name, table in tables.items():
            with open(tmps[name], "wb") as f:  # a file, not a path: pyarrow takes UTF-8 paths only
                pq.write_table(table, f)
    except BaseException:
        for tmp in tmps.values():
            tmp.unlink(missing_ok=True)
        for d in made:
            d.rmdir()
        raise
    for name, path in paths.items():
        os.replace(tmps[name], path)
    return paths
