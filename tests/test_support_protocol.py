"""Every case of the paper's support protocol (Sec. III) on hand-built geometry, no physics.

Disk i sits at (5, 5) with radius 0.5; a partner touches it when the centres are closer than
1. L = (4.3, 4.4) and R = (5.7, 4.4) touch i from below left and below right, and their
contact points (4.65, 4.7) and (5.35, 4.7) make a chord below i's centre.
"""
import numpy as np
import pytest

from sim.supports import (MAX_PASSES, _one_support_kept, _wall_and_disk_kept, full_rows, protocol_pass,
                          update_supports)
from tracker.events import SIDE_LEFT, SIDE_RIGHT, UNDEFINED as U, WALL as W

WIDTH = 10.0
I = (5.0, 5.0)
L = (4.3, 4.4)
R = (5.7, 4.4)
FAR = (9.0, 9.0)


def _rows(n):
    """Every disk a partner of every other: the protocol checks contact itself."""
    full_start = np.arange(n + 1, dtype=np.int64) * (n - 1)
    full_j = np.array([j for i in range(n) for j in range(n) if j != i], dtype=np.int64)
    return full_start, full_j


def apply(points, left, right, vy=-0.1, box_y=0.0, width=WIDTH, box_v=0.0):
    """One protocol pass for disk 0 of `points`, given its supports (left, right)."""
    pos = np.array(points, dtype=np.float64)
    vel = np.zeros_like(pos)
    vel[0, 1] = vy
    full_start, full_j = _rows(len(pos))
    return protocol_pass(pos, vel, 0, left, right, full_start, full_j, box_y, box_v, 0.5, width)


# (a) on the base
def test_a_still_on_base():
    assert apply([(5.0, 0.49)], W, W) == (W, W)


def test_a_left_the_base():
    assert apply([(5.0, 0.6)], W, W) == (U, U)


# (b) two supporting disks
def test_b1_supports_kept():
    assert apply([I, L, R], 1, 2) == (1, 2)


def test_b2_both_lost():
    assert apply([I, FAR, (1.0, 1.0)], 1, 2) == (U, U)


def test_b3_one_lost_other_kept_if_on_its_side_and_below():
    assert apply([I, L, FAR], 1, 2) == (1, U)
    assert apply([I, FAR, R], 1, 2) == (U, 2)


def test_b3_remaining_dropped_when_above():
    above_right = (5.7, 5.2)  # still touching, on the right, but above i
    assert apply([I, FAR, above_right], 1, 2) == (U, U)


def test_b4_right_support_moved_left_keeps_the_lower_as_left():
    moved = (4.8, 4.05)  # touching, now left of i and lower than L
    assert apply([I, L, moved], 1, 2) == (2, U)
    assert apply([I, (4.5, 4.3), (4.7, 4.5)], 1, 2) == (1, U)  # here L is the lower one: it stays


def test_b4_left_support_moved_right():
    moved = (5.3, 4.1)
    assert apply([I, moved, R], 1, 2) == (U, 1)  # moved (y 4.1) is lower than R (4.4)


def test_b4_both_supports_on_the_wrong_side():
    # L now right of i and R left of it, both touching: the right support is handled first,
    # so the lower of the two becomes the left one (module docstring); the passes that follow
    # put it back on its side and find the other: (R, L) as the fixed point.
    swapped_l, swapped_r = (5.7, 4.4), (4.3, 4.5)
    assert apply([I, swapped_l, swapped_r], 1, 2) == (1, U)
    pos = np.array([I, swapped_l, swapped_r], dtype=np.float64)
    n_left, n_right = np.array([1, U, U]), np.array([2, U, U])
    full_start, full_j = _rows(3)
    update_supports(pos, np.zeros_like(pos), n_left, n_right, full_start, full_j, 0.0, 0.0, 0.5, WIDTH,
                    0, False, np.zeros((8, 5), np.int64), 0, np.array([2, 1, 1]))
    assert (n_left[0], n_right[0]) == (2, 1)


def test_b5_chord_above_centre_drops_the_higher():
    assert apply([I, (4.1, 5.35), (5.95, 5.2)], 1, 2) == (U, 2)
    assert apply([I, (4.05, 5.2), (5.9, 5.35)], 1, 2) == (1, U)
    assert apply([I, (4.1, 5.3), (5.9, 5.3)], 1, 2) == (U, 2)  # equal heights: the left goes


# (c) one supporting disk
def test_c1_completed_by_a_contact_on_the_other_side():
    assert apply([I, FAR, R, L], U, 2) == (3, 2)
    assert apply([I, L, FAR], 1, U) == (1, U)  # nothing on the right: stays partial
    assert apply([I, L, R], 1, U) == (1, 2)


def test_c1_takes_the_lowest_contact_point():
    low, high = (4.25, 4.6), (4.1, 5.0)  # both touch on the left, both pass the chord test
    assert apply([I, R, high, low], U, 1) == (3, 1)
    assert apply([I, R, low, high], U, 1) == (2, 1)


def test_c1_a_tie_of_contact_heights_goes_to_the_lower_index():
    # Two candidates on the right with contact points at the same height; the partner list
    # given highest index first, so that the first one met is not the one the rule picks.
    pos = np.array([I, L, (5.6, 4.3), (5.2, 4.3)], dtype=np.float64)
    full_start = np.array([0, 3, 3, 3, 3], dtype=np.int64)
    full_j = np.array([3, 2, 1], dtype=np.int64)
    vel = np.zeros_like(pos)
    assert protocol_pass(pos, vel, 0, 1, U, full_start, full_j, 0.0, 0.0, 0.5, WIDTH) == (1, 2)


def test_c1_rejects_a_candidate_that_fails_the_chord():
    # contact points (4.525, 5.15) and (5.425, 4.95): at x = 5 the chord is at 5.04 > 5
    high_left, right_high = (4.05, 5.3), (5.85, 4.9)
    assert apply([I, right_high, high_left], U, 1) == (U, 1)


def test_c1_side_wall_completes_a_pair():
    i, right = (0.45, 5.0), (1.2, 4.4)  # i touches the left wall; chord (0, 5) -> (0.825, 4.7)
    assert apply([i, right], U, 1) == (W, 1)


def test_c2_support_moved_to_the_other_side():
    assert apply([I, (4.6, 4.2)], U, 1) == (1, U)
    assert apply([I, (5.4, 4.2)], 1, U) == (U, 1)


def test_c2_support_exactly_below_is_dropped():
    assert apply([I, (5.0, 4.1)], U, 1) == (U, U)


def test_c3_support_lost():
    assert apply([I, FAR], U, 1) == (U, U)


def test_c0_base_contact_completes_a_partial_disk():
    assert apply([(5.0, 0.49), (5.7, 0.0 + 0.1)], U, 1) == (W, W)


# (d) a side wall and a disk
def test_d1_wall_and_disk_kept():
    i, left = (WIDTH - 0.45, 5.0), (WIDTH - 1.2, 4.4)
    assert apply([i, left], 1, W) == (1, W)


def test_d2_both_lost():
    assert apply([(WIDTH - 2.0, 5.0), FAR], 1, W) == (U, U)


def test_d3_wall_lost_disk_kept_or_dropped():
    i = (WIDTH - 0.6, 5.0)  # off the wall
    assert apply([i, (WIDTH - 1.3, 4.4)], 1, W) == (1, U)
    assert apply([i, (WIDTH - 1.3, 5.5)], 1, W) == (U, U)  # the disk left is above i


def test_d3_disk_lost_wall_never_stays_alone():
    assert apply([(WIDTH - 0.45, 5.0), FAR], 1, W) == (U, U)
    assert apply([(0.45, 5.0), FAR], W, 1) == (U, U)


def test_d4_disk_moved_to_the_wall_side_replaces_the_wall():
    i = (WIDTH - 0.45, 5.0)
    assert apply([i, (WIDTH - 0.3, 4.05)], 1, W) == (U, 1)


def test_d5_chord_above_centre_drops_both():
    i = (WIDTH - 0.45, 5.0)
    assert apply([i, (WIDTH - 1.3, 5.4)], 1, W) == (U, U)


# (e) in the air
def test_e1_falling_onto_the_base():
    assert apply([(5.0, 0.49)], U, U) == (W, W)


def test_e_rising_disk_takes_no_support():
    assert apply([(5.0, 0.49)], U, U, vy=0.1) == (U, U)
    assert apply([I, L], U, U, vy=0.1) == (U, U)


def test_e2_first_support_on_its_side():
    assert apply([I, L], U, U) == (1, U)
    assert apply([I, R], U, U) == (U, 1)
    assert apply([I, (5.7, 5.2)], U, U) == (U, U)  # above i: not a support
    assert apply([I, (5.0, 4.1)], U, U) == (U, U)  # exactly below: on neither side


def test_e2_takes_the_lowest_contact_point():
    assert apply([I, (4.4, 4.6), (5.6, 4.3)], U, U) == (U, 2)
    assert apply([I, (4.4, 4.3), (5.6, 4.6)], U, U) == (1, U)


def test_a_moving_box_is_seen_from_the_box():
    # During a tap the base is at box_y and moves at box_v: "on the base" and "falling"
    # (case e) are measured against the box, not the lab.
    assert apply([(5.0, 0.79)], W, W, box_y=0.3) == (W, W)  # still on the raised base
    assert apply([(5.0, 0.79)], W, W) == (U, U)  # the same height with the base at 0
    assert apply([(5.0, 0.79)], U, U, box_y=0.3) == (W, W)  # (e1) onto the raised base
    # Rising in the lab at 0.1 while the box rises at 0.2: falling towards it, so it takes L.
    assert apply([I, L], U, U, vy=0.1, box_v=0.2) == (1, U)
    # Falling in the lab at 0.1 while the box falls at 0.3: rising from it, so it takes nothing.
    assert apply([I, L], U, U, vy=-0.1, box_v=-0.3) == (U, U)
    assert apply([(5.0, 0.79)], U, U, vy=-0.1, box_y=0.3, box_v=-0.3) == (U, U)


def test_b1_two_supports_are_kept_by_a_disk_touching_the_base():
    # Case (b) looks at the two supports only: touching the base does not make such a disk
    # base-supported (README, Supports); (c0) does so for a disk with one support.
    i, left, right = (5.0, 0.49), (4.3, 0.35), (5.7, 0.35)
    assert apply([i, left, right], 1, 2) == (1, 2)
    assert apply([i, left, (9.0, 9.0)], 1, U) == (W, W)


def test_e2_a_tie_of_contact_heights_goes_to_the_lower_index():
    # Two contacts below a falling disk at the same height, met higher index first.
    pos = np.array([I, (4.4, 4.3), (5.6, 4.3)], dtype=np.float64)
    vel = np.zeros_like(pos)
    vel[0, 1] = -0.1
    full_start = np.array([0, 2, 2, 2], dtype=np.int64)
    full_j = np.array([2, 1], dtype=np.int64)
    assert protocol_pass(pos, vel, 0, U, U, full_start, full_j, 0.0, 0.0, 0.5, WIDTH) == (1, U)


def test_e_a_wall_is_never_a_first_support():
    assert apply([(0.45, 5.0)], U, U) == (U, U)


def test_fixed_point_within_one_step_with_events():
    """A falling disk landing on L and R: (e2) then (c1) in the same step, one event per side."""
    pos = np.array([I, L, R, (1.0, 0.49)], dtype=np.float64)
    vel = np.zeros_like(pos)
    vel[0, 1] = -0.1
    n_left = np.array([U, U, U, W], dtype=np.int64)
    n_right = n_left.copy()
    nbr_start = np.array([0, 2, 2, 2, 2], dtype=np.int64)  # half list: (0,1), (0,2)
    nbr_j = np.array([1, 2], dtype=np.int64)
    full_start = np.zeros(5, np.int64)
    full_j = np.zeros(4, np.int64)
    full_rows(4, nbr_start, nbr_j, full_start, full_j)
    events = np.zeros((16, 5), np.int64)
    touching = np.ones(4, np.int64)  # every disk touches something (disk 3 the base)
    n_ev, changed, stuck = update_supports(pos, vel, n_left, n_right, full_start, full_j, 0.0, 0.0, 0.5,
                                           WIDTH, 7, True, events, 0, touching)
    assert (n_left[0], n_right[0]) == (1, 2)
    assert changed == 1 and stuck == 0 and n_ev == 2
    assert events[:2].tolist() == [[7, 0, SIDE_LEFT, U, 1], [7, 0, SIDE_RIGHT, U, 2]]
    # A second application changes nothing: the fixed point was reached inside the step.
    assert update_supports(pos, vel, n_left, n_right, full_start, full_j, 0.0, 0.0, 0.5, WIDTH, 8,
                           True, events, 0, touching) == (0, 0, 0)
    # A disk in the air that touches nothing is skipped: nothing to find, nothing changes.
    n_left[0] = n_right[0] = U
    touching[0] = 0
    assert update_supports(pos, vel, n_left, n_right, full_start, full_j, 0.0, 0.0, 0.5, WIDTH, 9,
                           True, events, 0, touching) == (0, 0, 0)


@pytest.mark.parametrize("seed", range(5))
def test_protocol_is_deterministic_and_iteration_settles(seed):
    rng = np.random.default_rng(seed)
    pos = np.column_stack([rng.uniform(0.5, 3.5, 30), rng.uniform(0.3, 3.0, 30)])
    vel = rng.normal(0, 0.1, (30, 2))
    full_start, full_j = _rows(30)
    out = []
    for _ in range(2):
        n_left = np.full(30, U, np.int64)
        n_right = n_left.copy()
        events = np.zeros((200, 5), np.int64)
        _, _, stuck = update_supports(pos, vel, n_left, n_right, full_start, full_j, 0.0, 0.0, 0.5, 4.0, 1,
                                      True, events, 0, np.ones(30, np.int64))
        assert stuck == 0
        out.append((n_left.copy(), n_right.copy()))
    assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])


def _reference_supports(pos, vel, n_left, n_right, full_start, full_j, box_y, width):
    """Every disk iterated to its fixed point with protocol_pass alone, no fast path."""
    left, right = n_left.copy(), n_right.copy()
    for i in range(len(pos)):
        for _ in range(MAX_PASSES):
            new = protocol_pass(pos, vel, i, left[i], right[i], full_start, full_j, box_y, 0.0, 0.5, width)
            if new == (left[i], right[i]):
                break
            left[i], right[i] = new
    return left, right


def _kind(left, right):
    """The protocol case a state falls in: a, b, c, d or e (DESIGN.md, Sec. 3)."""
    if left == W and right == W:
        return "a"
    if left >= 0 and right >= 0:
        return "b"
    if (left == W and right >= 0) or (right == W and left >= 0):
        return "d"
    if left >= 0 or right >= 0:
        return "c"
    return "e"


def _jittered_lattice(rng, width):
    """A triangular lattice of spacing 0.99 (neighbours overlap by 0.01), jittered, resting on the
    base and touching both side walls, with its supports found from scratch as it falls."""
    points = [(0.49 + 0.99 * c + (0.495 if r % 2 else 0.0), 0.49 + 0.857 * r)
              for r in range(8) for c in range(6 if r % 2 == 0 else 5)]
    pos = np.array(points) + rng.normal(0.0, 0.02, (len(points), 2))
    n = len(pos)
    vel = np.zeros_like(pos)
    vel[:, 1] = -0.1  # falling: case (e) may find first supports
    full_start, full_j = _rows(n)
    n_left = np.full(n, U, np.int64)
    n_right = n_left.copy()
    update_supports(pos, vel, n_left, n_right, full_start, full_j, 0.0, 0.0, 0.5, width, 0, False,
                    np.zeros((8 * n, 5), np.int64), 0, np.ones(n, np.int64))
    return pos, vel, n_left, n_right, full_start, full_j


# Even rows end at x = 5.44: their last disk touches a right wall at 5.93, the first the left.
LATTICE_WIDTH = 5.93


@pytest.mark.parametrize("seed", range(6))
def test_fast_paths_give_what_the_protocol_gives(seed):
    """update_supports skips a disk whose state protocol_pass would keep, by cheaper tests of
    its own ((a), (b1), (c1), (d1)); on a jittered packing, jittered again, it must agree with
    protocol_pass alone for every disk, whether the state was kept or not."""
    rng = np.random.default_rng(seed)
    width = LATTICE_WIDTH
    pos, vel, n_left, n_right, full_start, full_j = _jittered_lattice(rng, width)
    n = len(pos)
    kinds = {_kind(a, b) for a, b in zip(n_left, n_right)}
    assert kinds >= {"a", "b", "c", "d"}, kinds  # every fast path is exercised
    events = np.zeros((8 * n, 5), np.int64)
    for scale in [0.01] * 10 + [0.05] * 10:  # small moves keep most states, larger ones break them
        moved = pos + rng.normal(0.0, scale, pos.shape)
        expected = _reference_supports(moved, vel, n_left, n_right, full_start, full_j, 0.0, width)
        got_l, got_r = n_left.copy(), n_right.copy()
        update_supports(moved, vel, got_l, got_r, full_start, full_j, 0.0, 0.0, 0.5, width, 0, False, events, 0,
                        np.ones(n, np.int64))
        assert np.array_equal(got_l, expected[0]) and np.array_equal(got_r, expected[1])


def test_the_fast_path_tests_are_exactly_the_protocols():
    """The fast paths of cases (c) and (d) say "kept" exactly when protocol_pass keeps the state:
    a fast path that never fired, or fired once too often, would fail here. Every variant is
    seen both kept and changed: either wall, a first support on either side."""
    width = LATTICE_WIDTH
    outcomes = {}
    for seed in range(6):
        rng = np.random.default_rng(seed)
        pos, vel, n_left, n_right, full_start, full_j = _jittered_lattice(rng, width)
        for scale in [0.01] * 5 + [0.05] * 5 + [0.15] * 5:
            moved = pos + rng.normal(0.0, scale, pos.shape)
            for i, (left, right) in enumerate(zip(n_left, n_right)):
                kind = _kind(left, right)
                if kind not in ("c", "d"):
                    continue
                kept = protocol_pass(moved, vel, i, left, right, full_start, full_j, 0.0, 0.0, 0.5, width) == (left, right)
                if kind == "d":
                    fast = _wall_and_disk_kept(moved, i, left, right, 0.5, width, 1.0)
                    variant = "d, wall on the left" if left == W else "d, wall on the right"
                else:
                    fast = _one_support_kept(moved, i, left, right, full_start, full_j, 0.0, 0.5, width, 1.0)
                    variant = "c, first on the left" if left >= 0 else "c, first on the right"
                assert fast == kept, (seed, scale, i, left, right)
                outcomes.setdefault(variant, set()).add(kept)
    assert outcomes == {v: {True, False} for v in ("d, wall on the left", "d, wall on the right",
                                                    "c, first on the left", "c, first on the right")}, outcomes
    # (d4), too rare in a lattice: the disk slips under i to the wall's side, while the chord
    # through the wall's contact point still passes below i; only the side test sees it.
    for left, right, wall_x, sign in ((W, 1, 0.0, 1.0), (1, W, width, -1.0)):
        pos = np.array([(wall_x + sign * 0.45, 2.0), (wall_x + sign * 0.40, 1.1)])
        full_start, full_j = _rows(2)
        assert protocol_pass(pos, np.zeros_like(pos), 0, left, right, full_start, full_j, 0.0, 0.0, 0.5,
                             width) != (left, right)
        assert not _wall_and_disk_kept(pos, 0, left, right, 0.5, width, 1.0)



def test_the_step_gives_the_supports_of_a_separate_pass_after_it():
    """The supports the time step tracks are those of update_supports applied after each step
    to a bed run without support tracking (its motion does not depend on the supports), with
    that bed's own pair list and contact counts, carried step by step while the bed lands and
    supports change. This guards a step that applies the protocol elsewhere in the step: one
    that ran it for each disk inside the second kick, tried and measured slower, passed this
    test, and failed it when a disk's protocol ran before its kick or with another contact
    distance."""
    from sim import Scene, Simulation

    scene = Scene(n_particles=128, fill_height=40.0)
    n = scene.n_particles
    tracked = Simulation.random(scene, events=True)
    plain = Simulation.random(scene, supports=False)
    tracked.run(40_000)  # 4 sqrt(d/g): the bed is landing
    plain.run(40_000)
    n_left, n_right = tracked.n_left, tracked.n_right  # a common start
    events = np.zeros((2 * n, 5), np.int64)
    full_start = np.zeros(n + 1, np.int64)
    changes = 0
    for _ in range(1500):
        tracked.run(1)
        plain.run(1)
        assert np.array_equal(tracked._pos, plain._pos)
        full_j = np.zeros(2 * len(plain._nbr_j), np.int64)
        full_rows(n, plain._nbr_start, plain._nbr_j, full_start, full_j)
        contacts = plain.contacts()
        n_touch = np.bincount(contacts["i"].astype(np.int64), minlength=n)
        n_touch += np.bincount(contacts["j"][contacts["j"] >= 0].astype(np.int64), minlength=n)
        _, changed, _ = update_supports(plain._pos, plain._vel, n_left, n_right, full_start, full_j,
                                        plain.box_height, plain.box_velocity, scene.radius, scene.box_width,
                                        plain.step, False, events, 0, n_touch)
        changes += changed
        assert np.array_equal(n_left, tracked.n_left) and np.array_equal(n_right, tracked.n_right)
    assert changes > 100  # the comparison ran while supports changed (157 times)
