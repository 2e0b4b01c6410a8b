"""Projected wall time of an experiment from measured seconds per tap (the taps benchmark).

The experiment's beds (pipeline.beds.bed_tasks) are scheduled as run_experiment schedules
them: a bed starts on the first free worker once it is ready (a constant run once its parent has
saved its start), in the order the beds became ready. A tap takes the seconds measured with one
worker while a single bed is running and those measured with two workers busy otherwise: on
this VM a process runs slower while the other core is busy too (the taps section of
docs/benchmarks.md has both columns), so charging every tap the two-worker price would overstate
the time spent while only the ramp runs, before its first constant run branches off.

Not modelled: starting a worker process, and a constant run reading its start from its parent's
log (seconds, against hours of taps); and the two-worker seconds are those of a measured run in
which one bed may have finished before the other, so they include a little time alone.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.beds import bed_tasks
from pipeline.protocols import Experiment, Protocol
from sim import Scene


@dataclass(frozen=True)
class TapCost:
    """Seconds per tap against Gamma (linear interpolation), and seconds of a deposit."""

    gammas: np.ndarray
    seconds: np.ndarray
    deposit: float

    @classmethod
    def of(cls, saved, field: str = "wall_seconds") -> "TapCost":
        """From the SavedTap entries of a recorded run (mean seconds per Gamma, phases pooled);
        with field="settle_steps", steps instead of seconds."""
        taps = [e for e in saved if e.phase not in ("deposit", "start")]
        gammas = np.array(sorted({e.gamma for e in taps}))
        seconds = np.array([np.mean([getattr(e, field) for e in taps if e.gamma == g]) for g in gammas])
        return cls(gammas, seconds, float(np.mean([getattr(e, field) for e in saved if e.phase == "deposit"])))

    def of_tap(self, spec) -> float:
        if spec.phase == "deposit":
            return self.deposit
        if spec.phase == "start":  # a constant run's start is its parent's configuration
            return 0.0
        return float(np.interp(spec.gamma, self.gammas, self.seconds))


@dataclass(frozen=True)
class Projection:
    serial: float  # seconds on one worker (every tap at the one-worker price)
    wall: float  # seconds on the given workers
    alone: float  # of wall, the seconds during which a single bed ran


def _beds(protocol: Protocol):
    """The protocol's beds as run_experiment runs them, and each one's parent (an index, or None)."""
    tasks = bed_tasks(Experiment(Scene(), protocol), Path("projection"))
    index = {str(t.log_path): k for k, t in enumerate(tasks)}
    return tasks, [index.get(t.parent_log) for t in tasks]


def project(protocol: Protocol, alone: TapCost, shared: TapCost, workers: int = 2,
            saved: list[int] | None = None) -> Projection:
    """Seconds of the protocol's experiment on one worker and scheduled on `workers`; with
    `saved` (configurations already saved, per bed), the seconds still to go from there, each
    bed with a tap under way counted from that tap's start."""
    tasks, parent = _beds(protocol)
    costs = [([alone.of_tap(s) for s in t.schedule], [shared.of_tap(s) for s in t.schedule]) for t in tasks]
    saved = [0] * len(tasks) if saved is None else list(saved)  # configurations saved so far, per bed
    started = [0 < saved[k] < len(costs[k][0]) for k in range(len(tasks))]
    todo = [k for k in range(len(tasks)) if saved[k] < len(costs[k][0])]
    # Beds under way first (they hold workers now), then those ready, in bed order.
    queue = sorted((k for k in todo if started[k] or parent[k] is None or saved[parent[k]] > tasks[k].parent_tap),
                   key=lambda k: (not started[k], k))
    waiting = [k for k in todo if k not in queue]
    running: dict[int, float] = {}  # bed -> fraction of its current tap still to do
    clock = alone_time = 0.0
    while queue or running:
        while queue and len(running) < workers:
            running[queue.pop(0)] = 1.0
        price = 0 if len(running) == 1 else 1
        left = {k: running[k] * costs[k][price][saved[k]] for k in running}
        step = min(left.values())
        clock += step
        alone_time += step if price == 0 else 0.0
        for k in list(running):
            if left[k] <= step:
                saved[k] += 1
                running[k] = 1.0
                if saved[k] == len(costs[k][0]):
                    del running[k]
            else:
                running[k] = (left[k] - step) / costs[k][price][saved[k]]
        for k in [k for k in waiting if saved[parent[k]] > tasks[k].parent_tap]:
            waiting.remove(k)
            queue.append(k)
    if waiting:  # cannot happen while branch_tap picks a tap of the parent's own schedule
        raise ValueError(f"beds {waiting} never became ready")
    return Projection(sum(sum(c[0]) for c in costs), clock, alone_time)


def critical_path(protocol: Protocol, cost: TapCost) -> float:
    """The cost of the longest chain of taps that must run one after another: a bed's taps after
    those of its parent up to the configuration it starts from. No schedule on any number of
    workers finishes sooner than this chain at the one-worker price."""
    tasks, parent = _beds(protocol)

    def chain(k: int, taps: int) -> float:
        own = sum(cost.of_tap(s) for s in tasks[k].schedule[:taps])
        return own + (chain(parent[k], tasks[k].parent_tap + 1) if parent[k] is not None else 0.0)

    return max(chain(k, len(t.schedule)) for k, t in enumerate(tasks))


# A tap costs more the harder it shakes the bed: in the taps benchmark the steps per tap of the
# reference scene grow about as 1 + Gamma / 3 (92k steps at Gamma 0.5, ~255k at 6). Until the
# taps seen span FIT_SPAN_G in Gamma, the ETA scales that shape to them; then it fits a line.
SHAPE_PER_G = 1.0 / 3.0
FIT_SPAN_G, FIT_MIN_TAPS = 1.0, 5


def eta_seconds(protocol: Protocol, samples: list[tuple[str, float, float]], saved: list[int],
                workers: int) -> float | None:
    """Seconds still to go, from the (phase, Gamma, seconds) of the taps seen so far, every tap at
    the seconds fitted against Gamma, the beds scheduled as run_experiment schedules them. None
    before the first tap."""
    taps = [(g, t) for phase, g, t in samples if phase not in ("deposit", "start")]
    if not taps:
        return None
    gammas, seconds = np.array(taps).T
    top = max(float(gammas.max()), protocol.gamma_max, *protocol.constant_gammas)
    grid = np.array([0.0, top])
    if len(taps) >= FIT_MIN_TAPS and np.ptp(gammas) >= FIT_SPAN_G:
        b, a = np.polyfit(gammas, seconds, 1)
    else:
        a = float(np.mean(seconds / (1.0 + SHAPE_PER_G * gammas)))
        b = a * SHAPE_PER_G
    fitted = np.maximum(a + b * grid, 0.5 * seconds.min())  # a noisy slope must not make taps free
    deposits = [t for phase, _, t in samples if phase == "deposit"]
    cost = TapCost(grid, fitted, float(np.mean(deposits)) if deposits else float(seconds.mean()))
    return project(protocol, cost, cost, workers, saved).wall
