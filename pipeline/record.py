"""Recording one bed: its first configuration, then taps, each settled and saved (paper Sec. IV).

Every saved configuration gets a /taps message (with the digest of its supports and contacts,
phi and z), a /frames message and a /checkpoint, and ends a chunk of the log, so a killed run
keeps every tap it finished. A bed's first configuration is its deposit from the random start,
or, for a constant-Gamma run, the checkpoint its parent bed saved at that Gamma. With resume,
a bed whose log was cut short is continued from its last complete tap, bit for bit.
"""
from __future__ import annotations

import json
import multiprocessing
import os
import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from pipeline import log_schema as S
from pipeline.log_reader import LogCutAtStart, LogError, LogReader
from pipeline.log_writer import LogWriter
from pipeline.protocols import Protocol, TapSpec
from pipeline.recording import bed_log_name
from sim import Scene, Simulation, SimulationError, SineTap
from tracker.contacts import contact_set
from tracker.digest import digest
from tracker.events import EventBatch
from tracker.measures import coordination, packing_fraction, supported_disks, undefined_slots


def simple_schedule(gammas=()) -> tuple[TapSpec, ...]:
    """A deposit, then one tap at each Gamma (phase and branch "constant")."""
    return (TapSpec(0, "deposit", 0, "deposit", 0.0),) + tuple(
        TapSpec(k, "constant", 0, "constant", float(g)) for k, g in enumerate(gammas, start=1))


@dataclass(frozen=True)
class BedTask:
    """Everything a worker needs to record (or resume) one bed; picklable."""

    folder: str
    bed: int
    kind: str  # annealing / deposit / constant
    scene: Scene
    protocol: Protocol
    schedule: tuple[TapSpec, ...]
    parent_log: str | None = None  # a constant run starts from this log's checkpoint ...
    parent_tap: int | None = None  # ... saved at this tap
    resume: bool = False

    @property
    def log_path(self) -> Path:
        return Path(self.folder) / bed_log_name(self.bed)

    @property
    def progress_path(self) -> Path:
        return Path(self.folder) / f"bed-{self.bed:03d}.progress.jsonl"


@dataclass
class SavedTap:
    """What was saved at the end of one tap (tap 0 is the bed's first configuration)."""

    tap: int
    phase: str
    branch: str
    gamma: float
    settled: bool
    settle_steps: int
    step: int
    time: float
    digest: str
    n_contacts: int
    n_supported: int
    n_undefined_slots: int
    phi: float
    z: float
    log_offset: int = 0  # bytes of the log once this tap was saved
    wall_seconds: float = field(default=0.0)


@dataclass
class BedOutcome:
    bed: int
    status: str  # complete / failed: ...
    taps: int
    saved: list[SavedTap] = field(default_factory=list)


def configuration_digest(sim: Simulation) -> tuple[str, np.ndarray]:
    """The digest of the simulator's own supports and contacts, and its contact table."""
    c = sim.contacts()
    keys = contact_set(sim.scene.n_particles, c["i"], c["j"])
    return digest(sim.n_left, sim.n_right, keys), c


class _Sink:
    """Passes the simulator's event batches to the log, stamped with the simulation time."""

    def __init__(self, writer: LogWriter):
        self.writer = writer
        self.sim: Simulation | None = None

    def __call__(self, batch: EventBatch) -> None:
        self.writer.events(batch, self.sim.time)


def _checkpoint_of(log: Path, tap: int) -> dict:
    reader = LogReader(log)
    for topic, _, value in reader.messages():
        if topic == S.CHECKPOINT and value["tap"] == tap:
            return {name: value[name] for name, _ in S.CHECKPOINT_ARRAYS}
    raise LogError(f"{log}: no checkpoint of tap {tap} (is the parent bed that far?)")


def run_message(task: BedTask) -> dict:
    """The /run message that opens the bed's log."""
    run = {"scene": task.scene.to_dict(), "protocol": task.protocol.to_dict(), "seed": task.scene.seed,
           "bed": task.bed, "kind": task.kind, "schedule": len(task.schedule)}
    if task.parent_log is not None:
        run["start"] = {"log": Path(task.parent_log).name, "tap": task.parent_tap}
    return run


def resumable_log(task: BedTask) -> LogReader | None:
    """The bed's log to resume from; None when there is none to read (no file, or one cut before
    its first message). A file that is not this bed's log (foreign, damaged, another bed's or
    experiment's) raises LogError instead of being replaced or continued: it may be anything of
    the user's, and continuing another bed's log would give one whose /run message contradicts its
    taps. The coordinator calls it for every bed before any runs; the damage that only a read of
    the whole file finds, _resume_prefix finds."""
    log = task.log_path
    if not log.exists():
        return None
    try:
        reader = LogReader(log)
    except LogCutAtStart:
        return None
    except LogError as exc:
        raise _not_resumable(exc) from None
    expected = json.loads(S.encode_json(run_message(task)))  # as the log stores it: tuples are lists
    differ = [key for key in expected if reader.run.get(key) != expected[key]]
    if differ:
        raise _not_resumable(f"{log}: its /run message is not bed {task.bed} of this recording (its {differ[0]} "
                             "differs from the manifest's)")
    return reader


def _not_resumable(why) -> LogError:
    return LogError(f"{why}; move it away before resuming")


def _resume_prefix(task: BedTask):
    """Copy the complete taps of a cut log into a new log; return (writer, sim, next tap), or
    None when there is nothing to resume from (no log, or not one complete tap)."""
    log = task.log_path
    reader = resumable_log(task)
    if reader is None:
        return None
    try:
        raw = list(reader.raw_messages())
    except LogError as exc:
        raise _not_resumable(exc) from None
    ends = [k for k, (topic, _, _) in enumerate(raw) if topic == S.CHECKPOINT]
    if not ends:
        return None
    last = reader.decode(S.CHECKPOINT, raw[ends[-1]][2])
    tmp = log.with_suffix(".resume.mcap")
    writer = LogWriter(tmp, None)
    for topic, ns, data in raw[:ends[-1] + 1]:
        writer.copy(topic, ns, data)
        if topic in (S.RUN, S.CHECKPOINT):
            writer.end_tap()  # the same chunk boundaries as the original: a resumed log is the same bytes
    os.replace(tmp, log)  # from here on the new file is the log; the handle stays valid
    state = {name: last[name] for name, _ in S.CHECKPOINT_ARRAYS}
    return writer, state, int(last["tap"]) + 1


# Beds this process is recording (a Dask worker may run several in threads): an idle worker
# whose coordinator died may just exit. The watcher checks and exits holding the lock, so a bed
# that starts at that moment either counts first or never starts.
_BUSY = [0]
_BUSY_LOCK = threading.Lock()


def run_bed(task: BedTask, on_tap: Callable[[SavedTap], None] | None = None,
            on_progress: Callable[[Simulation, int], None] | None = None) -> BedOutcome:
    """Record (or resume) one bed; a numerical blow-up stops it with a clear status."""
    with _BUSY_LOCK:
        _BUSY[0] += 1
    try:
        return _record(task, on_tap, on_progress)
    finally:
        with _BUSY_LOCK:
            _BUSY[0] -= 1


def watch_coordinator(poll_seconds: float = 1.0) -> None:
    """Worker initializer: a thread that ends this worker once its coordinator has died and it
    records no bed. An idle pool worker waits on a queue whose write end it holds itself, so it
    would never notice a killed `arches record` and would live on; a busy one stops at its next
    check (_coordinator_gone in _record) and keeps its log whole."""
    def watch():
        while True:
            time.sleep(poll_seconds)
            with _BUSY_LOCK:
                if _BUSY[0] == 0 and _coordinator_gone():
                    os._exit(0)

    # Ctrl-C in a terminal reaches every process of the group: the coordinator alone handles
    # it (it ends its workers), so that no worker prints a KeyboardInterrupt traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=watch, name="arches-coordinator-watch", daemon=True).start()


def _record(task: BedTask, on_tap: Callable[[SavedTap], None] | None,
            on_progress: Callable[[Simulation, int], None] | None) -> BedOutcome:
    p = task.protocol
    scene = task.scene
    run = run_message(task)
    resumed = _resume_prefix(task) if task.resume else None
    saved: list[SavedTap] = []
    t_start = time.perf_counter()
    start_state = None
    if resumed is None and task.parent_log is not None:
        try:
            start_state = _checkpoint_of(Path(task.parent_log), task.parent_tap)
        except LogError as exc:
            return BedOutcome(task.bed, f"failed: cannot start from its parent: {exc}", 0)
    if resumed is not None:
        writer, state, first = resumed
    else:
        writer, state, first = LogWriter(task.log_path, run), None, 0
    status = "complete"
    with writer:
        sink = _Sink(writer)
        if state is not None:
            sim = Simulation.from_checkpoint(scene, state, event_sink=sink)
        elif task.parent_log is not None:
            sim = Simulation.from_checkpoint(scene, start_state, event_sink=sink)
            sim.reset_clock()  # a new bed: its own step count and clock start at zero
        else:
            sim = Simulation.random(scene, event_sink=sink)
        sink.sim = sim
        _write_progress(task, first, None, t_start)
        for spec in task.schedule[first:]:
            if _coordinator_gone():
                status = f"stopped at tap {spec.tap}: the coordinating process is gone"
                break
            t0 = time.perf_counter()
            tap = SineTap.from_gamma(spec.gamma, t_start=sim.time, omega=p.omega)
            writer.tap(sim.time, event="started", tap=spec.tap, phase=spec.phase, branch=spec.branch,
                       cycle=spec.cycle, gamma=spec.gamma, amplitude=tap.amplitude, step=sim.step, time=sim.time)
            start_step = sim.step
            if spec.phase == "start":
                settled = True  # the parent's settled configuration, taken as it is
            else:
                if spec.gamma > 0:
                    sim.set_box_motion(tap)

                def progress(s: Simulation, tap=spec.tap):
                    if _coordinator_gone():
                        raise _Orphaned
                    if p.frames_every:
                        _frame(writer, s, tap)
                    if on_progress is not None:
                        on_progress(s, tap)

                try:
                    result = sim.run_until_settled(p.max_tap_steps, p.settle_steps, p.settle_ke, progress=progress,
                                                   progress_every=p.frames_every or 50_000)
                except SimulationError as exc:
                    status = f"failed at tap {spec.tap}: {exc}"
                    break
                except _Orphaned:
                    status = f"stopped in tap {spec.tap}: the coordinating process is gone"
                    break
                sim.set_box_motion(None)
                settled = result.settled
            entry = _save(writer, sim, spec, tap.amplitude, settled, sim.step - start_step)
            entry.wall_seconds = time.perf_counter() - t0
            saved.append(entry)
            _write_progress(task, spec.tap + 1, entry, t_start)
            if on_tap is not None:
                on_tap(entry)
    done = first + len(saved)
    return BedOutcome(task.bed, status, done, saved)


class _Orphaned(Exception):
    """The worker's coordinating process died (killed `arches record`)."""


def _coordinator_gone() -> bool:
    """True in a worker process whose parent has died. A killed `arches record` would otherwise
    leave its workers writing their logs to the end of the bed, under a later `--resume`; they
    stop within one progress interval instead (the log keeps every complete tap)."""
    parent = multiprocessing.parent_process()
    return parent is not None and not parent.is_alive()


def _write_progress(task: BedTask, taps_done: int, entry: SavedTap | None, t_start: float) -> None:
    """A line appended to a file the coordinator reads (experiment.ProgressFile): progress and
    readiness of a bed, for any executor. One line per saved configuration, so that none goes
    unreported however many a bed saves between two looks; one write of a whole line, so that a
    reader finds complete lines and at most a partial last one."""
    info = {"bed": task.bed, "taps_done": taps_done, "taps_total": len(task.schedule),
            "seconds": time.perf_counter() - t_start}
    if entry is not None:
        info.update(gamma=entry.gamma, phase=entry.phase, settled=entry.settled,
                    settle_steps=entry.settle_steps, phi=entry.phi)
    with open(task.progress_path, "a") as f:
        f.write(json.dumps(info) + "\n")


def _frame(writer: LogWriter, sim: Simulation, tap: int) -> None:
    writer.frame(tap, sim.step, sim.time, sim.box_height, sim.positions, sim.angles, sim.velocities, sim.spins)


def _save(writer: LogWriter, sim: Simulation, spec: TapSpec, amplitude: float, settled: bool, steps: int) -> SavedTap:
    d, contacts = configuration_digest(sim)
    n_left, n_right = sim.n_left, sim.n_right
    scene = sim.scene
    pos = sim.positions
    entry = SavedTap(
        tap=spec.tap, phase=spec.phase, branch=spec.branch, gamma=spec.gamma, settled=settled, settle_steps=steps,
        step=sim.step, time=sim.time, digest=d, n_contacts=len(contacts),
        n_supported=supported_disks(n_left, n_right), n_undefined_slots=undefined_slots(n_left, n_right),
        phi=packing_fraction(pos, scene.box_width, scene.diameter),
        z=coordination(scene.n_particles, contacts["i"], contacts["j"]))
    writer.tap(sim.time, event="settled" if settled else "unsettled", tap=spec.tap, phase=spec.phase,
               branch=spec.branch, cycle=spec.cycle, gamma=spec.gamma, amplitude=amplitude, step=sim.step,
               time=sim.time, settle_steps=steps, digest=d, n_contacts=entry.n_contacts,
               n_supported=entry.n_supported, n_undefined_slots=entry.n_undefined_slots, phi=entry.phi, z=entry.z)
    _frame(writer, sim, spec.tap)
    writer.checkpoint(spec.tap, sim.step, sim.time, sim.checkpoint())
    entry.log_offset = writer.end_tap()
    return entry


def record_bed(scene: Scene, path: str | Path, gammas=(), protocol: Protocol | None = None,
               on_tap: Callable[[SavedTap], None] | None = None) -> list[SavedTap]:
    """Deposit one bed and tap it once at each Gamma, logging to `path` (tests, benchmarks)."""
    path = Path(path)
    protocol = protocol or Protocol(kind="deposit", constant_gammas=())
    task = BedTask(str(path.parent), 0, "deposit", scene, protocol, simple_schedule(gammas))
    outcome = run_bed(task, on_tap=on_tap)
    if task.log_path != path:
        os.replace(task.log_path, path)
    task.progress_path.unlink(missing_ok=True)
    if outcome.status != "complete":
        raise SimulationError(outcome.status)
    return outcome.saved
