"""Rerun recordings of a recording's beds: disks coloured by arch, arch links, box, metrics.

Entities, per bed NNN: /bed-NNN/disks (Points2D of the real radius, class id = arch size class,
colours from the annotation context on /bed-NNN), /bed-NNN/arch_links (LineStrips2D, one strip
per arch, left to right), /bed-NNN/box (the base and side walls at the box's height),
optionally /bed-NNN/supports (Arrows2D from each disk to its supports) and /bed-NNN/undefined
(disks with an undefined support); /metrics/bed-NNN/{phi,z,z_support,arches_per_disk,gamma}
against the tap index. Timelines: `tap` (sequence) and `sim_time` (duration); a log with frames
every K steps plays each tap as an animation. The recording has no wall-clock timeline and a
fixed start time; frames are sent with the columnar API in batches, so a long log never sits
in memory whole.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline import recording
from pipeline.log_reader import LogReader
from pipeline.replay import replay_log
from pipeline.tables import tap_measures
from tracker import arches as A
from tracker.events import UNDEFINED

# Annotation classes: not in an arch, arches of 2, 3, 4 and 5+ disks.
CLASSES = ((0, "not in an arch", (170, 170, 170)), (1, "arch of 2", (31, 119, 180)), (2, "arch of 3", (44, 160, 44)),
           (3, "arch of 4", (255, 127, 14)), (4, "arch of 5+", (214, 39, 40)))
METRICS = ("phi", "z", "z_support", "arches_per_disk", "gamma")
BATCH = 64  # frames per columnar batch


def arch_classes(n: int, arch_list) -> np.ndarray:
    classes = np.zeros(n, np.uint16)
    for members in arch_list:
        classes[members] = min(len(members), 5) - 1
    return classes


def parse_taps(text: str | None) -> tuple[int, int | None]:
    """'A:B' (either side may be empty) as a half-open range of tap indices."""
    if not text:
        return 0, None
    try:
        a, b = text.split(":")
        start, stop = (int(a) if a else 0), (int(b) if b else None)
    except ValueError:
        raise ValueError(f"--taps must look like A:B (tap indices), got {text!r}") from None
    if start < 0 or (stop is not None and stop <= start):
        raise ValueError(f"--taps {text!r} selects no tap")
    return start, stop


class _Batch:
    """Frames of one bed waiting to be sent as columns."""

    def __init__(self, rec, prefix: str, width: float, radius: float, supports: bool):
        self.rec, self.prefix, self.width, self.radius, self.supports = rec, prefix, width, radius, supports
        self.clear()

    def clear(self):
        self.tap, self.time, self.pos, self.cls, self.strips, self.n_strips = [], [], [], [], [], []
        self.box, self.undef, self.n_undef, self.arrows, self.n_arrows = [], [], [], [], []

    def add(self, tap: int, frame: dict, state, arch_list) -> None:
        n = len(frame["x"])
        pos = np.column_stack([frame["x"], frame["y"]]).astype(np.float32)  # lab frame: the box moves
        self.tap.append(tap)
        self.time.append(frame["time"])
        self.pos.append(pos)
        self.cls.append(arch_classes(n, arch_list))
        self.strips += [pos[m] for m in arch_list]
        self.n_strips.append(len(arch_list))
        y = float(frame["box_y"])
        top = y + max(float(pos[:, 1].max()) - y, 0.0) + 1.0
        self.box.append(np.array([[0, top], [0, y], [self.width, y], [self.width, top]], np.float32))
        undefined = np.nonzero((state.n_left == UNDEFINED) | (state.n_right == UNDEFINED))[0]
        self.undef.append(pos[undefined])
        self.n_undef.append(len(undefined))
        if self.supports:
            origins, vectors = [], []
            for side in (state.n_left, state.n_right):
                disks = np.nonzero(side >= 0)[0]
                origins.append(pos[disks])
                vectors.append(0.9 * (pos[side[disks]] - pos[disks]))
            self.arrows.append((np.concatenate(origins), np.concatenate(vectors)))
        if len(self.tap) >= BATCH:
            self.flush()

    def flush(self) -> None:
        import rerun as rr

        if not self.tap:
            return
        index = [rr.TimeColumn("tap", sequence=self.tap), rr.TimeColumn("sim_time", duration=self.time)]
        lengths = [len(p) for p in self.pos]
        self.rec.send_columns(f"{self.prefix}/disks", indexes=index, columns=rr.Points2D.columns(
            positions=np.concatenate(self.pos), radii=np.full(sum(lengths), self.radius, np.float32),
            class_ids=np.concatenate(self.cls)).partition(lengths))
        self.rec.send_columns(f"{self.prefix}/arch_links", indexes=index,
                              columns=rr.LineStrips2D.columns(strips=self.strips).partition(self.n_strips))
        self.rec.send_columns(f"{self.prefix}/box", indexes=index,
                              columns=rr.LineStrips2D.columns(strips=self.box).partition([1] * len(self.box)))
        undef = np.concatenate(self.undef) if sum(self.n_undef) else np.zeros((0, 2), np.float32)
        self.rec.send_columns(f"{self.prefix}/undefined", indexes=index, columns=rr.Points2D.columns(
            positions=undef, radii=np.full(len(undef), 0.15, np.float32)).partition(self.n_undef))
        if self.supports:
            counts = [len(o) for o, _ in self.arrows]
            self.rec.send_columns(f"{self.prefix}/supports", indexes=index, columns=rr.Arrows2D.columns(
                origins=np.concatenate([o for o, _ in self.arrows]),
                vectors=np.concatenate([v for _, v in self.arrows])).partition(counts))
        self.clear()


def _write_bed(rr, rec, log: Path, run: dict, prefix: str, first: int, stop: int | None, supports: bool) -> int:
    """Stream one bed's log (its /run message: run) into the recording; returns the frames sent."""
    scene = run["scene"]
    width, radius = float(scene["box_width"]), 0.5 * float(scene["diameter"])
    rec.log(prefix, rr.AnnotationContext([rr.AnnotationInfo(id=i, label=label, color=color)
                                          for i, label, color in CLASSES]), static=True)
    rec.log(f"{prefix}/undefined", rr.Points2D.from_fields(colors=[(255, 0, 255)]), static=True)
    metrics = {m: [] for m in METRICS}
    metric_taps: list[int] = []
    pending = []  # the saved configuration whose settled frame comes next
    batch = _Batch(rec, prefix, width, radius, supports)
    sent = 0

    def selected(tap: int) -> bool:
        return first <= tap and (stop is None or tap < stop)

    def on_tap(t):
        if selected(t.tap):
            pending[:] = [t]

    def on_frame(frame, state):
        nonlocal sent
        tap = int(frame["tap"])
        if not selected(tap):
            return
        arch_list = A.arches(state.n_left, state.n_right)
        if pending and pending[0].tap == tap and pending[0].step == frame["step"]:
            t = pending.pop()
            metric_taps.append(tap)
            measures = {**tap_measures(state, frame, scene, arch_list), "gamma": t.gamma}
            for metric in METRICS:
                metrics[metric].append(measures[metric])
        batch.add(tap, frame, state, arch_list)
        sent += 1

    replay_log(log, on_tap=on_tap, on_frame=on_frame, keep_taps=False)
    batch.flush()
    name = prefix.strip("/")
    for metric, values in metrics.items():
        if metric_taps:
            rec.log(f"/metrics/{name}/{metric}", rr.SeriesLines(names=f"{name} {metric}"), static=True)
            rec.send_columns(f"/metrics/{name}/{metric}", indexes=[rr.TimeColumn("tap", sequence=metric_taps)],
                             columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)))
    return sent


def write_rrd(source: Path, out: Path, taps: str | None = None, supports: bool = False) -> dict:
    """Write the .rrd for a recording folder or one log; returns counts for the caller."""
    import rerun as rr
    import rerun.blueprint as rrb

    source = Path(source)
    first, stop = parse_taps(taps)
    logs = recording.logs(source)
    name = recording.run_name(source)
    rec = rr.RecordingStream("arches", recording_id=f"arches-{name}")
    rec.set_log_time_enabled(False)
    rec.send_recording_start_time_nanos(0)
    # Named by the bed's number in its /run message, as the tables name it: a folder's missing
    # logs are skipped, and a single log may be any bed of its recording.
    runs = [LogReader(log).run for log in logs]
    prefixes = [f"/bed-{int(run.get('bed', k)):03d}" for k, run in enumerate(runs)]
    views = [rrb.Spatial2DView(origin=p, name=p.strip("/")) for p in prefixes]
    blueprint = rrb.Blueprint(
        rrb.Horizontal(rrb.Tabs(*views), rrb.TimeSeriesView(origin="/metrics", name="metrics"), column_shares=[3, 2]),
        rrb.TimePanel(timeline="tap"), collapse_panels=True)
    # Written beside out and renamed at the end: a log that turns out unreadable halfway leaves
    # no .rrd behind, and an existing out is untouched until the new one is complete. Kept in
    # memory and written by Python, not by rerun's file sink: that one logs a full disk and
    # carries on, and a cut .rrd went out under its final name with exit status 0.
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(out.name + ".partial")
    partial.open("wb").close()  # a folder that cannot be written fails here, in one line
    try:
        memory = rec.memory_recording()
        try:
            rec.send_blueprint(blueprint, make_active=True, make_default=True)
            frames = sum(_write_bed(rr, rec, log, run, prefix, first, stop, supports)
                         for log, run, prefix in zip(logs, runs, prefixes))
        finally:
            data = memory.drain_as_bytes()  # on a failure too: a sink dropped undrained warns on stderr
        if taps is not None and frames == 0:
            raise recording.RecordingError(f"--taps {taps} selects no saved configuration of {source}")
        with open(partial, "wb") as f:
            f.write(data)
        partial.replace(out)
    finally:
        partial.unlink(missing_ok=True)
    return {"beds": len(logs), "frames": frames, "path": out}
