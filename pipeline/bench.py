"""Simulator throughput on the reference scene, single thread (`arches bench`, `make bench`).

Figures: steps/s and particle-steps/s in the falling phase and in the dense settled bed, the
time to settle a deposit from the random start, the cost of recording contact events, and the
same for several Verlet skins (a skin near zero is a cell list rebuilt every step).
"""
from __future__ import annotations

import os
import platform
import time

import numba
import numpy as np

from pipeline.deposit import deposit
from sim import Scene, Simulation

DEFAULT_SKINS = (1e-6, 0.1, 0.2, 0.3, 0.5)  # a skin near zero: a cell list every step


def machine() -> str:
    model = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            model = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return (f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"numpy {np.__version__}, numba {numba.__version__}, single thread")


def _rate(sim: Simulation, steps: int, repeats: int = 3) -> float:
    """Best steps/s of `repeats` runs of `steps` steps (the state moves on between them)."""
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.run(steps)
        best = max(best, steps / (time.perf_counter() - t0))
    return best


def _settled_copy(scene: Scene, bed: Simulation, events: bool = False) -> Simulation:
    sim = Simulation(scene, bed.positions, bed.velocities, bed.spins, bed.angles, events=events)
    sim.run(5000)  # springs start from zero: let the bed take its load again
    if events:
        sim.take_events()
    return sim


def run_benchmarks(quick: bool = False, skins=None) -> int:
    skins = tuple(skins) if skins else DEFAULT_SKINS
    scene = Scene()
    steps = 5000 if quick else 20000
    n = scene.n_particles
    print(f"arches bench: reference scene ({n} disks, box {scene.box_width} d, dt = {scene.dt:g})")
    print(f"machine: {machine()}")
    Simulation.random(scene).run(10)  # compile (or load from cache) before timing anything

    bed = Simulation.random(scene)
    report = deposit(bed)
    print(f"deposit from the random start: {report.sim_time:.1f} sqrt(d/g) simulated, "
          f"{report.steps} steps in {report.wall_seconds:.1f} s ({report.steps_per_second:,.0f} steps/s), "
          f"{'at rest' if report.at_rest else 'NOT at rest'}, phi = {report.phi:.4f}, z = {report.z:.3f}")

    print()
    print("| skin (d) | falling steps/s | falling particle-steps/s | dense steps/s | dense particle-steps/s |")
    print("|---|---|---|---|---|")
    for skin in skins:
        s = scene.replace(skin=skin)
        falling = _rate(Simulation.random(s), steps)
        dense = _rate(_settled_copy(s, bed), steps)
        label = f"{skin:g}" + (" (cell list every step)" if skin < 1e-3 else "")
        print(f"| {label} | {falling:,.0f} | {falling * n:,.3g} | {dense:,.0f} | {dense * n:,.3g} |", flush=True)

    print()
    off = _settled_copy(scene, bed, events=False)
    on = _settled_copy(scene, bed, events=True)
    rate_off, rate_on = [], []
    for _ in range(3):  # interleave so that drifts of the machine hit both alike
        rate_off.append(_rate(off, steps, 1))
        rate_on.append(_rate(on, steps, 1))
        on.take_events()
    best_off, best_on = max(rate_off), max(rate_on)
    print(f"dense bed, skin {scene.skin} d: events off {best_off:,.0f} steps/s, events on {best_on:,.0f} "
          f"steps/s (on/off = {best_on / best_off:.3f})")
    return 0
