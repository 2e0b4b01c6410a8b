"""The same scene and seed give bit-identical runs; the neighbour skin changes nothing."""
import numpy as np

import sim

SCENE = sim.Scene(n_particles=64, box_width=8.0, fill_height=20.0)


def _run(scene, seed, steps=60000):
    s = sim.Simulation.random(scene, seed=seed, events=True)
    s.run(steps)
    return s


def _fingerprint(s):
    events = s.take_events()
    return (s.positions.tobytes(), s.velocities.tobytes(), s.spins.tobytes(), s.n_left.tobytes(),
            s.n_right.tobytes(), events.contact.tobytes(), events.support.tobytes())


def test_same_seed_is_bit_identical():
    a, b = _run(SCENE, 7), _run(SCENE, 7)
    assert len(a.contacts()) > 20  # the beds did collide, so the comparison means something
    assert _fingerprint(a) == _fingerprint(b)


def test_different_seeds_differ():
    a, b = _run(SCENE, 7, 100), _run(SCENE, 8, 100)
    assert not np.array_equal(a.positions, b.positions)
    assert not np.array_equal(a.velocities, b.velocities)


def test_skin_and_chunking_do_not_change_the_trajectory():
    # Pairs that do not touch add nothing and touching pairs are summed in a fixed order
    # (rows sorted by partner), so any skin gives the same bits if no contact is missed.
    ref = _run(SCENE, 3)
    other = sim.Simulation.random(SCENE.replace(skin=0.05), seed=3, events=True)
    for _ in range(60):
        other.run(1000)
    assert ref.n_rebuilds != other.n_rebuilds
    assert _fingerprint(ref) == _fingerprint(other)
