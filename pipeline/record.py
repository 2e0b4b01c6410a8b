"""Recording one bed: the initial deposit, then taps, each settled and saved (paper Sec. IV).

Every saved configuration gets a /taps message with the digest of its supports and contacts,
a /frames message and a /checkpoint, and ends a chunk of the log, so a killed run keeps every
tap it finished.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from pipeline.log_writer import LogWriter
from sim import Scene, Simulation, SineTap
from sim.simulation import SETTLE_KE, SETTLE_STEPS
from tracker.contacts import contact_set
from tracker.digest import digest
from tracker.events import UNDEFINED, EventBatch

OMEGA = 2.0  # the paper's tap frequency w, in sqrt(g/d)


@dataclass(frozen=True)
class TapPlan:
    """What to do to one bed: deposit, then tap at each Gamma in turn (phase names each tap)."""

    gammas: tuple[float, ...] = ()
    phases: tuple[str, ...] = ()
    settle_steps: int = SETTLE_STEPS
    settle_ke: float = SETTLE_KE
    max_tap_steps: int = 3_000_000  # 300 sqrt(d/g); a deposit from 100 d settles within 30
    frames_every: int = 0  # also save a frame every this many steps (0: settled frames only)
    omega: float = OMEGA

    def __post_init__(self):
        if not self.phases:
            object.__setattr__(self, "phases", ("constant",) * len(self.gammas))

    def describe(self) -> dict:
        d = asdict(self)
        d["gammas"], d["phases"] = list(self.gammas), list(self.phases)
        return d


@dataclass
class SavedTap:
    """What was saved at the end of one tap (tap 0 is the deposit)."""

    tap: int
    phase: str
    gamma: float
    settled: bool
    settle_steps: int
    step: int
    time: float
    digest: str
    n_contacts: int
    n_supported: int
    n_undefined_slots: int
    log_offset: int = 0  # bytes of the log once this tap was saved
    wall_seconds: float = field(default=0.0)


def configuration_digest(sim: Simulation) -> tuple[str, int]:
    """The digest of the simulator's own supports and contacts, and the number of contacts."""
    c = sim.contacts()
    keys = contact_set(sim.scene.n_particles, c["i"], c["j"])
    return digest(sim.n_left, sim.n_right, keys), len(keys)


class _Sink:
    """Passes the simulator's event batches to the log, stamped with the simulation time."""

    def __init__(self, writer: LogWriter):
        self.writer = writer
        self.sim: Simulation | None = None
        self.events = 0

    def __call__(self, batch: EventBatch) -> None:
        self.events += len(batch.contact) + len(batch.support)
        self.writer.events(batch, self.sim.time)


def record_bed(scene: Scene, plan: TapPlan, path: str | Path, bed: int = 0,
               on_tap: Callable[[SavedTap], None] | None = None,
               on_progress: Callable[[Simulation, int], None] | None = None) -> list[SavedTap]:
    """Deposit a bed from the scene's random start, tap it as planned, and log everything."""
    run = {"scene": scene.to_dict(), "protocol": plan.describe(), "seed": scene.seed, "bed": bed}
    saved = []
    with LogWriter(path, run) as writer:
        sink = _Sink(writer)
        sim = Simulation.random(scene, event_sink=sink)
        sink.sim = sim
        schedule = [("deposit", 0.0)] + list(zip(plan.phases, plan.gammas))
        for tap, (phase, gamma) in enumerate(schedule):
            t0 = time.perf_counter()
            amplitude = gamma / plan.omega**2
            writer.tap(sim.time, event="started", tap=tap, phase=phase, gamma=gamma, amplitude=amplitude,
                       step=sim.step, time=sim.time)
            if gamma > 0:
                sim.set_box_motion(SineTap(amplitude=amplitude, t_start=sim.time, omega=plan.omega))
            start_step = sim.step

            def progress(s: Simulation, tap=tap):
                if plan.frames_every:
                    _frame(writer, s, tap)
                if on_progress is not None:
                    on_progress(s, tap)

            result = sim.run_until_settled(plan.max_tap_steps, plan.settle_steps, plan.settle_ke,
                                           progress=progress, progress_every=plan.frames_every or 50_000)
            sim.set_box_motion(None)
            entry = _save(writer, sim, tap, phase, gamma, amplitude, result.settled, sim.step - start_step)
            entry.wall_seconds = time.perf_counter() - t0
            saved.append(entry)
            if on_tap is not None:
                on_tap(entry)
    return saved


def _frame(writer: LogWriter, sim: Simulation, tap: int) -> None:
    writer.frame(tap, sim.step, sim.time, sim.box_height, sim.positions, sim.angles, sim.velocities, sim.spins)


def _save(writer, sim, tap, phase, gamma, amplitude, settled, steps) -> SavedTap:
    d, n_contacts = configuration_digest(sim)
    n_left, n_right = sim.n_left, sim.n_right
    entry = SavedTap(tap=tap, phase=phase, gamma=gamma, settled=settled, settle_steps=steps, step=sim.step,
                     time=sim.time, digest=d, n_contacts=n_contacts,
                     n_supported=int(np.count_nonzero((n_left != UNDEFINED) & (n_right != UNDEFINED))),
                     n_undefined_slots=int(np.count_nonzero(n_left == UNDEFINED) + np.count_nonzero(n_right == UNDEFINED)))
    writer.tap(sim.time, event="settled" if settled else "unsettled", tap=tap, phase=phase, gamma=gamma,
               amplitude=amplitude, step=sim.step, time=sim.time, settle_steps=steps, digest=d,
               n_contacts=n_contacts, n_supported=entry.n_supported, n_undefined_slots=entry.n_undefined_slots)
    _frame(writer, sim, tap)
    writer.checkpoint(tap, sim.step, sim.time, sim.checkpoint())
    entry.log_offset = writer.end_tap()
    return entry
