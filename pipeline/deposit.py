"""The initial deposit of a bed, run until it settles by the paper's criterion (Sec. IV):
supports unchanged for 10^4 steps with the bed at rest (sim.Simulation.run_until_settled)."""
import math
import time
from dataclasses import dataclass

from sim import Scene, Simulation
from tracker.measures import coordination, packing_fraction

MAX_TIME = 300.0  # in sqrt(d/g); a 100 d drop lands within 15 and settles within about 30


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
            + (" (settled: supports unchanged for 10^4 steps)" if self.at_rest
               else " (NOT settled: stopped at the time limit)"),
            f"speed            {self.steps_per_second:,.0f} steps/s ({self.wall_seconds:.1f} s wall)",
            f"kinetic energy   {self.kinetic_energy_per_disk:.3g} m g d per disk",
            f"bed height       {self.bed_height:.2f} d (top of the highest disk)",
            f"packing fraction {phi_text(self.phi, ', see README')}",
            f"coordination z   {self.z:.3f} contacts per disk",
        ]


def phi_text(phi: float, more: str = "") -> str:
    """phi for a report line: a bed too shallow for the bulk band has none (nan)."""
    return f"{phi:.4f} (bulk band{more})" if math.isfinite(phi) else f"n/a (bed too shallow for the bulk band{more})"


def deposit(sim: Simulation, max_time: float = MAX_TIME, progress=None) -> DepositReport:
    """Run sim until it settles (or max_time passes)."""
    scene: Scene = sim.scene
    n = scene.n_particles
    start_step, t0 = sim.step, time.perf_counter()
    result = sim.run_until_settled(int(round(max_time / scene.dt)), progress=progress, progress_every=20_000)
    wall = time.perf_counter() - t0
    pos = sim.positions
    contacts = sim.contacts()
    return DepositReport(
        steps=sim.step - start_step,
        sim_time=sim.time,
        wall_seconds=wall,
        at_rest=result.settled,
        kinetic_energy_per_disk=sim.kinetic_energy() / n,
        bed_height=float(pos[:, 1].max() + scene.radius),
        phi=packing_fraction(pos, scene.box_width, scene.diameter),
        z=coordination(n, contacts["i"], contacts["j"]),
    )
