"""Accuracy measurements against the analytic linear spring-dashpot (paper Eq. 2).

Shared by the tests (tests/test_collisions.py, tests/test_energy.py) and the benchmarks
(`arches bench`): one head-on collision, its restitution and duration averaged over where in a
step it starts, and the energy error of a bouncing bed without damping or friction.
"""
from __future__ import annotations

import numpy as np

import sim

# Where in a step a contact starts and ends moves one collision's error around; averaging
# over collisions started at evenly spread fractions of a step gives the expected error.
PHASES = 8


def collide(scene: sim.Scene, wall: bool, phase: float) -> tuple[float, float]:
    """Restitution and contact duration of one head-on collision at relative speed 1, without
    gravity; phase in [0, 1) shifts the start by that fraction of a step."""
    scene = scene.replace(n_particles=1 if wall else 2, gravity=0.0, velocity_std=0.0, box_width=20.0,
                          fill_height=10.0)
    shift = phase * scene.dt * 0.5
    if wall:  # a disk flying at the left wall
        s = sim.Simulation(scene, [[1.0 - 2 * shift, 5.0]], [[-1.0, 0.0]], events=True)
    else:
        s = sim.Simulation(scene, [[9.0 + shift, 5.0], [11.0 - shift, 5.0]], [[0.5, 0.0], [-0.5, 0.0]],
                           events=True)
    s.run(int(round(1.5 / scene.dt)))
    events = s.take_events().contact
    if list(events["kind"]) != [1, 0]:
        raise AssertionError(f"a head-on collision gave the contact events {list(events['kind'])}, not open, close")
    v = s.velocities
    e = v[0, 0] if wall else v[1, 0] - v[0, 0]
    return float(e), float((events["step"][1] - events["step"][0]) * scene.dt)


def restitution_error(scene: sim.Scene, wall: bool) -> tuple[float, float]:
    """Relative errors of the mean e_n and of the mean contact duration over PHASES collisions."""
    reduced_mass = scene.mass if wall else 0.5 * scene.mass
    e_exact = sim.restitution(scene, reduced_mass)
    tc_exact = sim.contact_duration(scene, reduced_mass)
    runs = np.array([collide(scene, wall, k / PHASES) for k in range(PHASES)])
    return abs(runs[:, 0].mean() / e_exact - 1), abs(runs[:, 1].mean() / tc_exact - 1)


def energy_error(dt: float, seed: int, duration: float = 2.0) -> float:
    """Largest relative energy error of 40 disks bouncing in a box for `duration`, without
    damping or friction (velocity Verlet conserves energy to O(dt^2) there)."""
    scene = sim.Scene(n_particles=40, box_width=8.0, fill_height=12.0, gamma_n=0.0, gamma_s=0.0,
                      mu=0.0, dt=dt, seed=seed)
    s = sim.Simulation.random(scene)
    e0 = s.kinetic_energy() + s.potential_energy()
    every = int(round(0.01 / dt))  # sample at the same times for every dt
    errors = []
    for _ in range(int(round(duration / 0.01))):
        s.run(every)
        errors.append(s.kinetic_energy() + s.potential_energy() - e0)
    return float(np.max(np.abs(errors)) / e0)
