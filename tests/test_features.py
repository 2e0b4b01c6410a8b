"""Kernel variants: a feature compiled out changes speed, never the physics of a scene that
does not use it (sim/step.py kernel_for)."""
import numpy as np

import sim
from sim import step as kernel

SMALL = sim.Scene(n_particles=48, box_width=7.0, fill_height=20.0, seed=4)


def _run(scene, features, steps=4000):
    s = sim.Simulation.random(scene, supports=features.supports, events=features.events)
    s._features = lambda: features  # force the variant, whatever the scene would pick
    s.run(steps)
    return s


def test_a_frictionless_scene_is_the_same_with_friction_compiled_in_or_out():
    scene = SMALL.replace(mu=0.0)
    compiled_in = _run(scene, kernel.Features(friction=True))
    compiled_out = _run(scene, kernel.Features(friction=False))
    # mu = 0 caps every tangential force at zero, so the variants must agree bit for bit.
    assert np.array_equal(compiled_in.positions, compiled_out.positions)
    assert np.array_equal(compiled_in.n_left, compiled_out.n_left)


def test_the_scene_picks_the_variant_it_needs():
    plain = sim.Simulation.random(SMALL.replace(mu=0.0, rotation=False), supports=False)
    assert plain._features() == kernel.Features(friction=False, rotation=False, supports=False, events=False)
    full = sim.Simulation.random(SMALL, events=True)
    assert full._features() == kernel.Features(friction=True, rotation=True, supports=True, events=True)


def test_without_rotation_no_disk_spins_but_friction_still_acts():
    s = sim.Simulation.random(SMALL.replace(rotation=False))
    s.run(30000)  # the bed lands: sliding contacts with friction
    assert np.all(s.spins == 0.0) and np.all(s.angles == 0.0)
    assert np.any(s.contacts()["f_t"] != 0.0)


def test_events_compiled_out_leave_the_trajectory_unchanged():
    quiet = _run(SMALL, kernel.Features(events=False))
    logged = _run(SMALL, kernel.Features(events=True))
    # Writing events only records what happened; it must not perturb a single bit.
    assert np.array_equal(quiet.positions, logged.positions)
    assert len(logged.take_events().contact) > 0


def test_the_flat_pair_loops_give_the_nested_loop_s_run_bit_for_bit():
    # A deposit's first 4 sqrt(d/g) (landing, contacts opening and closing, the list rebuilt),
    # through both pair loops; the flat loops sum each disk's forces in the nested loop's order.
    nested = _run(SMALL, kernel.Features(events=True), steps=40_000)
    flat = _run(SMALL, kernel.Features(events=True, flat=True), steps=40_000)
    assert np.array_equal(nested.positions, flat.positions)
    assert np.array_equal(nested.spins, flat.spins)
    assert np.array_equal(nested.n_left, flat.n_left) and np.array_equal(nested.n_right, flat.n_right)
    assert nested.n_rebuilds > 1
    a, b = nested.take_events(), flat.take_events()
    assert np.array_equal(a.support, b.support)
    # Within a step the flat loops write a disk's wall events after all pair events, not after
    # its own: the same events, in another order inside the step.
    assert len(a.contact) > 100 and np.array_equal(np.sort(a.contact), np.sort(b.contact))


def test_large_beds_take_the_flat_pair_loops():
    n = kernel.FLAT_PAIRS_FROM
    large = sim.Scene(n_particles=n, box_width=70.0, fill_height=2.0 * n / 60.0)
    assert sim.Simulation.random(large)._features().flat
    assert not sim.Simulation.random(SMALL)._features().flat
