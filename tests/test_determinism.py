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


def test_a_seed_given_to_random_is_the_scene_seed():
    given = sim.Simulation.random(SCENE, seed=7)
    assert given.scene.seed == 7  # what a log's /run message records
    assert np.array_equal(given.positions, sim.Simulation.random(SCENE.replace(seed=7)).positions)


def test_different_seeds_differ():
    a, b = _run(SCENE, 7, 100), _run(SCENE, 8, 100)
    assert not np.array_equal(a.positions, b.positions)
    assert not np.array_equal(a.velocities, b.velocities)


def test_skin_and_chunking_do_not_change_the_trajectory():
    # Pairs that do not touch add nothing and touching pairs are summed in a fixed order
    # (rows sorted by partner), so any skin gives the same bits if no contact is missed.
    # A skin of 1e-6 d rebuilds the list every step, where one step's drift is much longer
    # than the skin: the list is built at the positions the forces see, so nothing is missed
    # there either (built before the drift, as once, contacts opened a step late).
    ref = _run(SCENE, 3)
    expected = _fingerprint(ref)  # once: it takes the events
    for skin in (0.05, 1e-6):
        other = sim.Simulation.random(SCENE.replace(skin=skin), seed=3, events=True)
        for _ in range(60):
            other.run(1000)
        assert ref.n_rebuilds != other.n_rebuilds
        assert _fingerprint(other) == expected, skin
