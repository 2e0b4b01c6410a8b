"""The beds of an experiment: one per seed with the protocol's deposit and ramps, then, for an
annealing, one constant-Gamma run per Gamma and per bed, each starting from the tap of its
parent's first decreasing ramp nearest that Gamma (protocols.branch_tap)."""
from __future__ import annotations

from pathlib import Path

from pipeline.protocols import Experiment, annealing_schedule, branch_tap, constant_schedule
from pipeline.record import BedTask


def bed_tasks(experiment: Experiment, folder: Path) -> list[BedTask]:
    p, scene = experiment.protocol, experiment.scene
    schedule = tuple(annealing_schedule(p))
    tasks = [BedTask(str(folder), b, p.kind, scene.replace(seed=scene.seed + b), p, schedule)
             for b in range(p.beds)]
    if p.kind == "annealing":
        for parent in list(tasks):
            for gamma in p.constant_gammas:
                start = branch_tap(p, gamma)
                tasks.append(BedTask(str(folder), len(tasks), "constant", parent.scene, p,
                                     tuple(constant_schedule(p, start.gamma)),
                                     parent_log=str(parent.log_path), parent_tap=start.tap))
    return tasks
