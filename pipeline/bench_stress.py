"""Stress benchmarks of numerical stability: the long checks (tests/test_stress.py has the quick ones).

A small bed tapped many times in a row at Gamma cycling between 0.5 and 10, the reference
scene dropped from 100 d and tapped at Gamma 10 at the paper's dt and just below the dt limit,
and a resting crystal at fractions of the dt limit. Every check asks for a physical state --
finite values, every disk inside the box, overlaps bounded, energy bounded -- or a clean stop
with a SimulationError, never silent garbage. `bench_stress(quick)` prints a Markdown section.

The helpers (state checks, energy bounds, the crystal) are shared with tests/test_stress.py.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from sim import Scene, Simulation, SimulationError, SineTap, max_stable_dt
from sim.scene import MIN_STEPS_PER_CONTACT

# Velocity Verlet does not conserve energy exactly: it oscillates by about (w dt)^2 / 8 of the
# energy in the springs, and every accepted dt has w dt <= pi / MIN_STEPS_PER_CONTACT for the
# stiffest contact. The energy checks allow this share of the total energy on top of a bound.
VERLET_SLACK = (math.pi / MIN_STEPS_PER_CONTACT) ** 2 / 8.0

# Settled 2D beds of frictional disks lie between random loose packing (phi ~ 0.76; 0.70 leaves
# room for the walls of a narrow box) and the triangular crystal (phi = pi / sqrt(12)). The mean
# height of a bed above its lowest layer scales as 1 / phi, so between two settled states of one
# bed it can change at most by the ratio of these two.
PHI_LOOSE = 0.70
PHI_CRYSTAL = math.pi / math.sqrt(12.0)
SETTLED_HEIGHT_RATIO = PHI_CRYSTAL / PHI_LOOSE

MAX_TAP_STEPS = 3_000_000  # the protocol's default (pipeline.protocols.Protocol.max_tap_steps)
SAMPLE_EVERY = 2_000  # steps between the state checks during a run (the kernel checks every step)
OMEGA = 2.0  # the paper's tap frequency


def energy(sim: Simulation) -> float:
    return sim.kinetic_energy() + sim.potential_energy()


def worst_overlap(sim: Simulation) -> float:
    overlaps = sim.contacts()["overlap"]
    return float(overlaps.max()) if len(overlaps) else 0.0


def state_violations(sim: Simulation) -> list[str]:
    """What is unphysical about the state: non-finite values, disks outside the box, overlaps
    of scene.max_overlap or more. A centre may come closer to a wall than a radius only by an
    overlap, so the box bounds are the walls moved in by R - max_overlap."""
    scene = sim.scene
    pos, vel, spins = sim.positions, sim.velocities, sim.spins
    if not (np.isfinite(pos).all() and np.isfinite(vel).all() and np.isfinite(spins).all()):
        return ["a non-finite position, velocity or spin"]
    out = []
    inset = scene.radius - scene.max_overlap * scene.diameter
    x, y = pos[:, 0], pos[:, 1]
    if x.min() < inset or x.max() > scene.box_width - inset or y.min() < sim.box_height + inset:
        out.append(f"a disk centre outside the box (x in [{x.min():.4g}, {x.max():.4g}], "
                   f"lowest y - base {y.min() - sim.box_height:.4g})")
    overlap = worst_overlap(sim)
    if overlap >= scene.max_overlap * scene.diameter:
        out.append(f"an overlap of {overlap:.3g} d, at least scene.max_overlap")
    return out


def tap_work_bound(scene: Scene, gamma: float, omega: float = OMEGA) -> float:
    """A generous bound on the energy a tap gives the bed: the box moves at most V = Gamma g / w
    and rises A = Gamma g / w^2; a disk bouncing elastically off a wall at V leaves it 2 V
    faster, and inelastic contacts only lose energy, so each disk gains at most
    m (2 V)^2 / 2 + m g A."""
    v = gamma * scene.gravity / omega
    a = gamma * scene.gravity / omega**2
    return scene.n_particles * scene.mass * (2.0 * v * v + scene.gravity * a)


def mean_height(sim: Simulation) -> float:
    """Mean centre height above the centres of disks resting on the base (the 1 / phi scale)."""
    return float(np.mean(sim.positions[:, 1]) - sim.scene.radius)


def impact_overlap_bound(sim: Simulation) -> float:
    """The deepest overlap any disk of a falling bed can reach on landing: a linear spring-dashpot
    hit at speed v compresses by at most v sqrt(m_eff / k_n) (the dashpot only shortens it), v
    is at most sqrt(v0^2 + 2 g h) from the disk's own start, and m_eff is at most m (the base;
    two disks have m / 2)."""
    scene = sim.scene
    drop = sim.positions[:, 1] - scene.radius
    speed = np.sqrt(np.sum(sim.velocities**2, axis=1) + 2.0 * scene.gravity * drop)
    return float(speed.max() * math.sqrt(scene.mass / scene.k_n))


def triangular_crystal(columns: int, rows: int, spacing: float = 1.0) -> tuple[np.ndarray, float]:
    """Disks on a triangular lattice of the given spacing (below d: compressed by d - spacing),
    rows of `columns` and `columns - 1` disks in turn, and the box width it fills: the walls and
    the base sit where the lattice's mirror images would, so they overlap each disk by half as
    much as two disks overlap."""
    half = 0.5 * spacing
    rise = spacing * math.sqrt(3.0) / 2.0
    rows_xy = [
        [(half + spacing * (k + 0.5 * (r % 2)), half + r * rise) for k in range(columns - r % 2)]
        for r in range(rows)
    ]
    return np.array([xy for row in rows_xy for xy in row]), columns * spacing


@dataclass
class RunCheck:
    """What a checked run saw at its samples: the worst overlap, the highest energy, the
    problems found (empty if it stayed physical), and whether it settled."""

    settled: bool = False
    steps: int = 0
    worst_overlap: float = 0.0
    peak_energy: float = -math.inf
    problems: tuple[str, ...] = ()


def settle_checked(sim: Simulation, max_steps: int, energy_cap: float, every: int = SAMPLE_EVERY) -> RunCheck:
    """run_until_settled, checking the state and energy <= energy_cap every `every` steps and
    at the end. A SimulationError is recorded as a problem (the caller decides if it was due)."""
    check = RunCheck()

    def sample(s: Simulation) -> None:
        check.worst_overlap = max(check.worst_overlap, worst_overlap(s))
        e = energy(s)
        check.peak_energy = max(check.peak_energy, e)
        found = state_violations(s)
        if e > energy_cap:
            found.append(f"energy {e:.6g} above its bound {energy_cap:.6g}")
        if found and not check.problems:
            check.problems = (f"step {s.step}: " + "; ".join(found),)

    start = sim.step
    try:
        result = sim.run_until_settled(max_steps, progress=sample, progress_every=every)
        check.settled = result.settled
    except SimulationError as exc:
        check.problems += (str(exc),)
    check.steps = sim.step - start
    sample(sim)
    return check


def tap_checked(sim: Simulation, gamma: float, max_steps: int = MAX_TAP_STEPS) -> RunCheck:
    """One tap (pipeline.record's protocol) under the energy bound of tap_work_bound."""
    cap = energy(sim) + tap_work_bound(sim.scene, gamma) + VERLET_SLACK * abs(energy(sim))
    sim.set_box_motion(SineTap.from_gamma(gamma, t_start=sim.time, omega=OMEGA))
    check = settle_checked(sim, max_steps, cap)
    sim.set_box_motion(None)
    if not check.settled and not check.problems:
        check.problems = (f"did not settle in {max_steps} steps",)
    return check


def deposit_checked(sim: Simulation, max_time: float = 300.0) -> RunCheck:
    """The deposit: the box is at rest, so the energy may only fall (up to the Verlet slack)."""
    e0 = energy(sim)
    check = settle_checked(sim, round(max_time / sim.scene.dt), e0 + VERLET_SLACK * abs(e0))
    if not check.settled and not check.problems:
        check.problems = (f"did not settle in {max_time:g} sqrt(d/g)",)
    return check


def gamma_cycle(k: int, low: float = 0.5, high: float = 10.0, period: int = 20) -> float:
    """Gamma of tap k: a triangle wave from low up to high and back, `period` taps long."""
    phase = k % period
    up = phase if phase <= period // 2 else period - phase
    return low + (high - low) * up / (period // 2)


@dataclass
class Marathon:
    taps: int
    seconds: float
    cpu_seconds: float  # the machine is shared: CPU time is the figure that scales
    worst_overlap: float
    worst_energy_ratio: float  # peak energy during a tap over its bound, minus the start energy
    height_ratios: tuple[float, float]  # lowest and highest settled mean height / the deposit's
    problems: tuple[str, ...]


def tap_marathon(scene: Scene, taps: int) -> Marathon:
    """Deposit, then `taps` taps on the same bed at gamma_cycle(k), checked during and after each."""
    t0, c0 = time.perf_counter(), time.process_time()
    sim = Simulation.random(scene)
    first = deposit_checked(sim)
    problems = first.problems
    reference = mean_height(sim)
    lo = hi = 1.0
    worst_overlap_seen, worst_ratio, done = first.worst_overlap, 0.0, 0
    for k in range(taps):
        if problems:
            break
        gamma = gamma_cycle(k)
        start = energy(sim)
        check = tap_checked(sim, gamma)
        done += 1
        worst_overlap_seen = max(worst_overlap_seen, check.worst_overlap)
        worst_ratio = max(worst_ratio, (check.peak_energy - start) / tap_work_bound(scene, gamma))
        ratio = mean_height(sim) / reference
        lo, hi = min(lo, ratio), max(hi, ratio)
        problems = tuple(f"tap {k + 1} (Gamma {gamma:.3g}): {p}" for p in check.problems)
        if not 1.0 / SETTLED_HEIGHT_RATIO <= ratio <= SETTLED_HEIGHT_RATIO:
            problems += (f"tap {k + 1}: settled mean height {ratio:.3f} of the deposit's",)
    return Marathon(done, time.perf_counter() - t0, time.process_time() - c0, worst_overlap_seen, worst_ratio, (lo, hi), problems)


def crystal_motion(dt_fraction: float, duration: float = 3.0) -> tuple[float, float]:
    """Largest spin and speed left in a resting 33-disk crystal after `duration` at this fraction
    of the dt limit; nothing moves a crystal at rest, so both should decay to round-off."""
    positions, width = triangular_crystal(6, 6)
    scene = Scene(n_particles=len(positions), box_width=width, fill_height=20.0)
    scene = scene.replace(dt=dt_fraction * max_stable_dt(scene))
    sim = Simulation(scene, positions)
    sim.run(round(duration / scene.dt))
    return float(np.abs(sim.spins).max()), float(np.sqrt(np.sum(sim.velocities**2, axis=1)).max())


def _verdict(problems) -> str:
    return "pass" if not problems else "FAIL: " + problems[0]


def _reference_row(label: str, scene: Scene, gamma: float) -> tuple[str, str, str]:
    """Reference-size drop from fill_height and one tap, with the kernel held to the impact bound."""
    t0 = time.perf_counter()
    start = Simulation.random(scene)
    bound = impact_overlap_bound(start)
    sim = Simulation(scene.replace(max_overlap=bound / scene.diameter), start.positions, start.velocities)
    dep = deposit_checked(sim)
    problems = dep.problems
    figures = (f"{scene.n_particles} disks, dt = {scene.dt:.3g}; deposit {dep.steps:,} steps "
               f"({'settled' if dep.settled else 'NOT settled'}), worst overlap {dep.worst_overlap:.3g} d "
               f"(impact bound {bound:.3g} d, held every step, of the tap too: its throw lands slower than "
               f"the drop); ")
    if problems:
        figures += "no tap"
    else:
        tap = tap_checked(sim, gamma)
        problems += tap.problems
        figures += f"Gamma {gamma:g} tap {tap.steps:,} steps, worst overlap {tap.worst_overlap:.3g} d"
    figures += f"; {time.perf_counter() - t0:.0f} s"
    return label, _verdict(problems), figures


def bench_stress(quick: bool = False, taps: int = 10_000) -> None:
    """Print the stress checks as a Markdown table (quick: 100 taps, 128 disks in the paper's box)."""
    n_taps = 100 if quick else taps
    rows = []
    small = Scene(n_particles=32, box_width=6.0, fill_height=20.0, seed=2)
    m = tap_marathon(small, n_taps)
    per_tap = m.cpu_seconds / max(m.taps, 1)
    rows.append((
        f"{n_taps:,} taps in a row, Gamma 0.5 .. 10 and back every 20 taps",
        _verdict(m.problems),
        (f"{m.taps:,} taps of {small.n_particles} disks in {m.seconds:.0f} s ({m.cpu_seconds:.0f} s CPU, "
         f"{per_tap:.2f} s per tap: 10^4 taps take {1e4 * per_tap / 60:.0f} min of one core); worst overlap "
         f"{m.worst_overlap:.3g} d; worst energy gain {m.worst_energy_ratio:.3f} of the tap's work bound; "
         f"settled mean height {m.height_ratios[0]:.3f} .. {m.height_ratios[1]:.3f} of the deposit's"),
    ))
    fractions = (0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 0.95, 1.0)
    motion = [crystal_motion(f) for f in fractions]
    unstable = [f for f, (w, v) in zip(fractions, motion) if max(w, v) >= 1e-6]
    rows.append((
        "resting crystal (33 disks) stays at rest at every accepted dt",
        "pass" if not unstable else f"FAIL: set moving from dt = {unstable[0]:g} max_stable_dt",
        "largest spin / speed after 3 sqrt(d/g) at dt / max_stable_dt = "
        + ", ".join(f"{f:g}: {w:.1e} / {v:.1e}" for f, (w, v) in zip(fractions, motion)),
    ))
    # The paper's box and drop height; quick: a quarter of the disks (the quick preset's 128).
    reference = Scene(n_particles=128) if quick else Scene()
    near = reference.replace(dt=0.95 * max_stable_dt(reference))
    rows.append(_reference_row("paper's box: drop from 100 d, tap at Gamma 10", reference, 10.0))
    rows.append(_reference_row("paper's box at 0.95 max_stable_dt: drop from 100 d, tap at Gamma 10", near, 10.0))
    print("### Stress tests")
    print()
    print("| check | result | figures |")
    print("|---|---|---|")
    for row in rows:
        print("| " + " | ".join(cell.replace("|", "/") for cell in row) + " |", flush=True)


if __name__ == "__main__":
    import sys

    bench_stress(quick="--quick" in sys.argv)
