"""The initial deposit of a bed, run until it is at rest (paper Sec. IV).

Until the support-based settle criterion exists, "at rest" means the kinetic energy per disk
fell below REST_KE, checked every CHECK_EVERY steps, or MAX_TIME passed.
"""
import time
from dataclasses import dataclass

from sim import Scene, Simulation
from tracker.measures import coordination, packing_fraction

REST_KE = 1e-6  # per disk, in m g d: a disk of the bed moving at about 1e-3 sqrt(g d)
CHECK_EVERY = 1000
MAX_TIME = 60.0  # in sqrt(d/g); a 100 d drop lands within 15 and settles within about 25


@dataclass(frozen=True)
class DepositReport:
    """What a deposit measured: simulated time, speed and the settled bed."""

    steps: int
    sim_time: float
    wall_seconds: float
    at_rest: bool
    kinetic_energy_per_disk: float
    bed_height: float
    phi: float
    z: float

    @property
    def steps_per_second(self) -> float:
        return self.steps / self.wall_seconds if self.wall_seconds > 0 else float("inf")

    def lines(self) -> list[str]:
        return [
            f"simulated time   {self.sim_time:.2f} sqrt(d/g) in {self.steps} steps"
            + ("" if self.at_rest else " (not at rest: stopped at the time limit)"),
            f"speed            {self.steps_per_second:,.0f} steps/s ({self.wall_seconds:.1f} s wall)",
            f"kinetic energy   {self.kinetic_energy_per_disk:.3g} m g d per disk",
            f"bed height       {self.bed_height:.2f} d (top of the highest disk)",
            f"packing fraction {self.phi:.4f} (bulk band, see README)",
            f"coordination z   {self.z:.3f} contacts per disk",
        ]


def deposit(sim: Simulation, max_time: float = MAX_TIME, progress=None) -> DepositReport:
    """Run sim until its kinetic energy per disk is below REST_KE (or max_time passes)."""
    scene: Scene = sim.scene
    n = scene.n_particles
    start_step, t0 = sim.step, time.perf_counter()
    max_steps = int(round(max_time / scene.dt))

    def at_rest(s: Simulation) -> bool:
        if progress is not None:
            progress(s)
        return s.kinetic_energy() / n < REST_KE

    rested = sim.run_until(at_rest, max_steps=max_steps, check_every=CHECK_EVERY)
    wall = time.perf_counter() - t0
    pos = sim.positions
    contacts = sim.contacts()
    return DepositReport(
        steps=sim.step - start_step,
        sim_time=sim.time,
        wall_seconds=wall,
        at_rest=rested,
        kinetic_energy_per_disk=sim.kinetic_energy() / n,
        bed_height=float(pos[:, 1].max() + scene.radius),
        phi=packing_fraction(pos, scene.box_width, scene.diameter),
        z=coordination(n, contacts["i"], contacts["j"]),
    )
