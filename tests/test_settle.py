"""The settle criterion: supports unchanged for 10^4 steps, box at rest, bed not in the air."""
import math

import numpy as np

import sim
from sim.simulation import SETTLE_KE, SETTLE_STEPS

SMALL = sim.Scene(n_particles=64, box_width=8.0, fill_height=20.0, seed=2)


def _cloud():
    """30 disks at rest, high in the box and apart: they fall freely for about 9 time units."""
    scene = sim.Scene(n_particles=30, box_width=8.0, fill_height=20.0)
    x, y = np.meshgrid(np.linspace(1.0, 7.0, 6), np.linspace(40.0, 48.0, 5))
    return sim.Simulation(scene, np.column_stack([x.ravel(), y.ravel()]))


def test_a_bed_in_the_air_is_never_saved():
    # Every support stays undefined, hence "unchanged", for the whole fall (~90,000 steps).
    falling = _cloud()
    result = falling.run_until_settled(max_steps=60_000)
    assert not result.settled and result.steps == 60_000
    assert np.all(falling.positions[:, 1] > 20.0)
    # The literal rule (no kinetic-energy guard) would have saved it at 10^4 steps.
    literal = _cloud().run_until_settled(max_steps=60_000, ke_per_disk=math.inf)
    assert literal.settled and literal.steps == SETTLE_STEPS


def test_the_count_waits_for_the_box_to_stop():
    bed = sim.Simulation.random(SMALL)
    assert bed.run_until_settled(max_steps=3_000_000).settled
    tap = sim.SineTap.from_gamma(0.05, t_start=bed.time)  # a weak tap: the bed stays put
    bed.set_box_motion(tap)
    bed.run(5_000)
    assert bed.unchanged_steps == 0  # the box is moving
    assert bed.run_until_settled(max_steps=1_000_000).settled
    # The count started when the box stopped, so at least 10^4 steps passed after that.
    assert bed.time - tap.t_end >= (SETTLE_STEPS - 1) * SMALL.dt


def test_after_a_strong_tap_the_bed_is_saved_only_once_it_has_landed():
    bed = sim.Simulation.random(SMALL)
    bed.run_until_settled(max_steps=3_000_000)
    bed.set_box_motion(sim.SineTap.from_gamma(4.99, t_start=bed.time))
    result = bed.run_until_settled(max_steps=3_000_000)
    assert result.settled
    assert bed.kinetic_energy() / SMALL.n_particles < SETTLE_KE
    contacts = bed.contacts()
    touching = np.zeros(SMALL.n_particles, bool)
    touching[contacts["i"]] = True
    touching[contacts["j"][contacts["j"] >= 0]] = True
    assert touching.all()  # no disk is still flying
    assert bed.protocol_cap_hits == 0
