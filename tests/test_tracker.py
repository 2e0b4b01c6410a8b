"""The reducer, arches and measures on hand-made inputs."""
import numpy as np
import pytest

from conftest import mutual_pair_count_any_side
from tracker import arches as A
from tracker.contacts import contact_set, key_pairs, per_disk_counts
from tracker.events import CLOSE, OPEN, UNDEFINED as U, WALL as W, EventBatch, contact_batch, support_batch
from tracker.measures import coordination, undefined_slots, z_support, z_support_eq1
from tracker.reducer import ReplayError, TrackerState, reduce


def _batch(contacts=(), supports=()):
    return EventBatch(contact_batch(np.array(contacts, np.int64).reshape(-1, 4)),
                      support_batch(np.array(supports, np.int64).reshape(-1, 5)))


def test_reducer_rebuilds_contacts_and_supports():
    s0 = TrackerState.initial(4)
    b = _batch(contacts=[(1, OPEN, 0, 1), (1, OPEN, 2, -1), (2, CLOSE, 0, 1), (3, OPEN, 0, 1), (3, OPEN, 1, 3)],
               supports=[(1, 0, 1, U, 1), (2, 0, 1, 1, U), (3, 0, 0, U, 1), (3, 2, 0, U, W), (3, 2, 1, U, W)])
    s1 = reduce(s0, b)
    assert sorted(zip(*key_pairs(4, s1.contacts))) == [(0, 1), (1, 3), (2, -1)]
    assert s1.n_left.tolist() == [1, U, W, U] and s1.n_right.tolist() == [U, U, W, U]
    assert (s1.contact_step, s1.support_step) == (3, 3)


def test_reducer_is_pure():
    s0 = TrackerState.initial(3)
    b = _batch(contacts=[(1, OPEN, 0, 1)], supports=[(1, 1, 0, U, 0)])
    frozen = (s0.contacts.copy(), s0.n_left.copy(), s0.n_right.copy(), b.contact.copy(), b.support.copy())
    s1, s2 = reduce(s0, b), reduce(s0, b)
    assert s1.digest() == s2.digest()
    assert np.array_equal(s0.contacts, frozen[0]) and np.array_equal(s0.n_left, frozen[1])
    assert np.array_equal(s0.n_right, frozen[2]) and np.array_equal(b.contact, frozen[3])
    assert np.array_equal(b.support, frozen[4])
    assert s0.digest() != s1.digest()
    # A batch without contact events keeps its input's contacts: the arrays are read-only, so an
    # edit in place cannot change both states (it could).
    s3 = reduce(s1, _batch(contacts=[], supports=[(2, 1, 0, 0, U)]))
    with pytest.raises(ValueError, match="read-only"):
        s3.contacts[:] = 0
    assert np.array_equal(s1.contacts, s3.contacts)


def test_inputs_that_describe_no_bed_are_refused():
    # Each of these returned a number or a state (z_support 4.0, a self-pair [[0, 0]], a digest).
    with pytest.raises(ValueError, match="one length"):
        z_support([W, W, W], [W], 0)
    with pytest.raises(ValueError, match="one length"):
        A.mutual_pairs([W, 0, W], [1])
    with pytest.raises(ValueError, match="its own support"):
        A.mutual_pairs([0, U], [0, U])
    with pytest.raises(ReplayError, match="disk indices below 3"):
        TrackerState.from_configuration([99, U, U], [U, U, U], [])
    with pytest.raises(ReplayError, match="does not name a pair"):
        TrackerState.from_configuration([U, U, U], [U, U, U], [10**6])
    # Positions as two rows x, y (as a table's columns stack): spans returned [0.0] silently.
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        A.spans(np.zeros((2, 5)), [np.array([0, 1])])


@pytest.mark.parametrize("contacts,supports,message", [
    ([(1, CLOSE, 0, 1)], [], "alternate"),  # closing a contact that is not open
    ([(1, OPEN, 0, 1), (2, OPEN, 0, 1)], [], "alternate"),  # opened twice
    ([(2, OPEN, 0, 1), (1, OPEN, 0, 2)], [], "step order"),
    ([(1, OPEN, 1, 0)], [], "impossible pair"),  # disk pairs come with i < j
    ([(1, OPEN, 0, 7)], [], "impossible pair"),
    ([], [(1, 0, 0, 1, U)], "do not chain"),  # old value differs from the state
    ([], [(1, 0, 2, U, 1)], "impossible"),  # side 2
    ([], [(1, 1, 0, U, 1)], "impossible"),  # disk 1 its own support: it was accepted
])
def test_reducer_rejects_inconsistent_events(contacts, supports, message):
    with pytest.raises(ReplayError, match=message):
        reduce(TrackerState.initial(3), _batch(contacts, supports))


def test_arches_are_chains_of_mutually_stable_disks():
    # 0-1-2 form a three-disk arch (0 supports 1 on its left and 1 supports 0 on its right,
    # and so on), 3-4 a pair, 5 rests on 1 and 2 without being their support.
    n_left = np.array([W, 0, 1, W, 3, 1])
    n_right = np.array([1, 2, W, 4, W, 2])
    arches = A.arches(n_left, n_right)
    assert [a.tolist() for a in arches] == [[0, 1, 2], [3, 4]]
    assert A.mutual_pairs(n_left, n_right).tolist() == [[0, 1], [1, 2], [3, 4]]
    assert mutual_pair_count_any_side(n_left, n_right) == 3
    n_of_s = A.size_distribution(6, arches)
    assert n_of_s[1] == 1 and n_of_s[2] == 1 and n_of_s[3] == 1
    assert A.arch_labels(6, arches).tolist() == [0, 0, 0, 1, 1, -1]
    x = np.array([[0.0, 0], [1, 0], [2.5, 0], [5, 0], [6, 0], [2, 1]])
    assert A.spans(x, arches).tolist() == [2.5, 1.0]


def test_support_numbers_and_eq1():
    n_left = np.array([W, 0, 1, W, 3, 1, U])
    n_right = np.array([1, 2, W, 4, W, U, U])
    arches = A.arches(n_left, n_right)
    n_of_s = A.size_distribution(7, arches)
    m = len(A.mutual_pairs(n_left, n_right))
    zs, z1 = z_support(n_left, n_right, m), z_support_eq1(n_of_s)
    assert undefined_slots(n_left, n_right) == 3
    assert zs == pytest.approx(2 * (11 - 3) / 7)
    assert z1 - zs == pytest.approx(2 * 3 / 7)  # 2 x undefined slots / N


def test_contact_keys_and_coordination():
    i, j = np.array([0, 0, 1, 2]), np.array([1, -1, 2, -3])
    keys = contact_set(3, i, j)
    assert per_disk_counts(3, keys).tolist() == [2, 2, 2]
    assert coordination(3, i, j) == pytest.approx(6 / 3)


def test_disk_area_between_two_lines_matches_quadrature():
    from tracker.measures import disk_area_between

    # The chord at height t is 2 sqrt(r^2 - (t - y)^2): its midpoint-rule integral over [lo, hi].
    r = 0.5
    for y, lo, hi in [(1.0, 0.0, 3.0), (1.0, 0.8, 1.1), (1.0, 1.3, 2.0), (2.0, 0.0, 1.6), (1.0, 1.6, 2.0)]:
        t = np.linspace(lo, hi, 200_001)
        mid = 0.5 * (t[1:] + t[:-1])
        chord = 2 * np.sqrt(np.clip(r * r - (mid - y) ** 2, 0.0, None))
        expected = float(np.sum(chord * np.diff(t)))
        assert disk_area_between(np.array([y]), r, lo, hi)[0] == pytest.approx(expected, abs=1e-6)


def test_packing_fraction_matches_a_pixel_count_in_the_bulk_band():
    # A jittered triangular crystal, 8 d wide and 12 rows high; phi counted on a grid of
    # 1600 x 1600 points of the band [2 d, top - 3 d] written out here (DESIGN.md Sec. 4): the
    # pixel count's error is about perimeter x pixel / area, under 1e-3 here.
    from tracker.measures import packing_fraction

    rng = np.random.default_rng(5)
    rows = [(x + 0.5 * (k % 2), 0.5 + k * 0.9) for k in range(12) for x in np.arange(0.55, 7.5, 1.05)]
    xy = np.array(rows) + rng.uniform(-0.01, 0.01, size=(len(rows), 2))
    gaps = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)) + np.eye(len(xy)) * 9
    assert gaps.min() > 1.0  # no overlaps: the disks' union is their sum, as phi counts it
    width = 8.2
    top = xy[:, 1].max() + 0.5
    lo, hi = 2.0, top - 3.0
    gx, gy = np.meshgrid((np.arange(1600) + 0.5) * width / 1600, lo + (np.arange(1600) + 0.5) * (hi - lo) / 1600)
    inside = np.zeros(gx.shape, bool)
    for x, y in xy:
        inside |= (gx - x) ** 2 + (gy - y) ** 2 < 0.25
    assert packing_fraction(xy, width) == pytest.approx(inside.mean(), abs=1e-3)
    assert 0.7 < inside.mean() < 0.9  # a dense crystal (pi / sqrt(12) = 0.907 when touching)
