"""Both pair loops of the force computation, on beds laid one after another in memory as the
growth benchmark's probe lays them: each bed gets the forces it gets alone, bit for bit,
whichever loop runs (the probe's rows would otherwise time different work)."""
import numpy as np

import sim
from pipeline import bench_growth

SCENE = sim.Scene(n_particles=48, box_width=7.0, fill_height=15.0)
FORCE, TORQUE = bench_growth.FORCE, bench_growth.TORQUE


def _landed(seed: int) -> sim.Simulation:
    bed = sim.Simulation.random(SCENE.replace(seed=seed))
    bed.run(100_000)  # 10 sqrt(d/g): the disks have fallen the 15 d and press on each other and the walls
    return bed


def test_beds_one_after_another_get_the_forces_each_gets_alone_in_both_loops():
    beds = [_landed(1), _landed(2)]
    n = SCENE.n_particles
    nested = bench_growth._one_after_another(beds)
    bench_growth._evaluator(False)(1, *nested)
    for flat in (False, True):
        together = bench_growth._one_after_another(beds)
        bench_growth._evaluator(flat)(1, *together)
        for b, bed in enumerate(beds):
            assert len(bed.contacts()) > n  # a bed at rest, not disks in flight
            alone = bench_growth._one_after_another([bed])
            bench_growth._evaluator(flat)(1, *alone)
            # The same arithmetic in the same order on the same numbers: bitwise equal.
            np.testing.assert_array_equal(together[FORCE][b * n:(b + 1) * n], alone[FORCE])
            np.testing.assert_array_equal(together[TORQUE][b * n:(b + 1) * n], alone[TORQUE])
        np.testing.assert_array_equal(together[FORCE], nested[FORCE])
        np.testing.assert_array_equal(together[TORQUE], nested[TORQUE])
    # The two beds differ, so a shuffled concatenation could not pass.
    assert not np.array_equal(nested[FORCE][:n], nested[FORCE][n:])
