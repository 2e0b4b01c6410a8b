"""Supports of real settled 512-disk beds obey the protocol's geometry; Eq. 1 holds."""
import numpy as np
import pytest

from conftest import brute_force_contacts, mutual_pair_count_any_side
from pipeline.replay import replay_log
from tracker import arches as A
from tracker.contacts import key_pairs
from tracker.events import BASE, LEFT_WALL, RIGHT_WALL, UNDEFINED, WALL
from tracker.measures import undefined_slots, z_support, z_support_eq1
from tracker.static import above_chord, partners_of, stabilizing_pairs

import sim

SCENE = sim.Scene(seed=4)


@pytest.fixture(scope="module")
def settled(reference_log):
    path, saved = reference_log
    result = replay_log(path, keep_frames=True)
    assert len(result.taps) == 3 and all(t.frame is not None for t in result.taps)
    return result


def test_every_support_is_a_touching_contact_on_its_side_below_the_centre(settled):
    n, width = SCENE.n_particles, SCENE.box_width
    for tap in settled.taps:
        assert tap.settled
        pos = np.column_stack([tap.frame["x"], tap.frame["y"]])
        state = tap.state
        contacts = set(zip(*(a.tolist() for a in key_pairs(n, state.contacts))))
        # The logged contact set is exactly the set of overlapping pairs in the saved frame.
        assert contacts == brute_force_contacts(pos, SCENE)
        partners = partners_of(n, state.contacts)
        for i in range(n):
            left, right = int(state.n_left[i]), int(state.n_right[i])
            if left == WALL and right == WALL:
                assert BASE in partners[i], f"tap {tap.tap}: disk {i} base-supported off the base"
                continue
            for support, side, wall in ((left, -1, LEFT_WALL), (right, 1, RIGHT_WALL)):
                if support >= 0:
                    assert support in partners[i], f"disk {i}: support {support} not in contact"
                    assert np.sign(pos[support, 0] - pos[i, 0]) == side
                elif support == WALL:
                    assert wall in partners[i], f"disk {i}: wall support without wall contact"
            if left != UNDEFINED and right != UNDEFINED:
                code = lambda s, wall: wall if s == WALL else s  # noqa: E731
                assert above_chord(pos, i, code(left, LEFT_WALL), code(right, RIGHT_WALL), width)
            elif left == WALL or right == WALL:
                pytest.fail(f"tap {tap.tap}: disk {i} has a wall as its only support")


def test_partly_supported_disks_are_about_a_tenth_and_explained(settled):
    n = SCENE.n_particles
    for tap in settled.taps:
        pos = np.column_stack([tap.frame["x"], tap.frame["y"]])
        state = tap.state
        partners = partners_of(n, state.contacts)
        reasons = {"no valid pair": 0, "first support in no valid pair": 0, "no support, a pair exists": 0,
                   "first support in a valid pair": 0}
        for i in np.nonzero((state.n_left == UNDEFINED) | (state.n_right == UNDEFINED))[0]:
            pairs = stabilizing_pairs(pos, i, partners[i], SCENE.box_width)
            first = state.n_left[i] if state.n_left[i] != UNDEFINED else state.n_right[i]
            if not pairs:
                reasons["no valid pair"] += 1
            elif first == UNDEFINED:
                reasons["no support, a pair exists"] += 1
            elif not any(first in p for p in pairs):
                reasons["first support in no valid pair"] += 1
            else:
                reasons["first support in a valid pair"] += 1
        partial = sum(reasons.values())
        print(f"tap {tap.tap}: {partial} of {n} disks without two supports: {reasons}")
        # The issue: "of the order of 10% of the disks in this scene; far more points to a bug".
        assert 0.02 * n < partial < 0.25 * n
        # Case (c1) completes a first support whenever a partner on the other side passes
        # the chord test, so a first support that belongs to a valid pair is a bug.
        assert reasons["first support in a valid pair"] == 0
        # A disk without any support while a pair exists was rising whenever it could have
        # caught one (case e): a small remainder at most.
        assert reasons["no support, a pair exists"] <= 0.2 * partial


def test_eq1_and_support_number_differ_by_the_undefined_slots(settled):
    n = SCENE.n_particles
    for tap in settled.taps:
        s = tap.state
        arches = A.arches(s.n_left, s.n_right)
        m = len(A.mutual_pairs(s.n_left, s.n_right))
        assert m == mutual_pair_count_any_side(s.n_left, s.n_right)  # links always join left-right
        zs, z1 = z_support(s.n_left, s.n_right, m), z_support_eq1(A.size_distribution(n, arches))
        assert z1 - zs == pytest.approx(2 * undefined_slots(s.n_left, s.n_right) / n, abs=1e-12)
        # Settled beds of this scene give z_support 3.09-3.12 on average and about 0.03 from bed to
        # bed (24 beds, docs/benchmarks.md, accuracy): five such spreads either side.
        assert 2.95 < zs < 3.25 and len(arches) > 10
