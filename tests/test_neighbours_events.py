"""The Verlet list misses no contact, and contact events fold back to the contact set."""
import numpy as np

import sim
import sim.simulation as simulation
from conftest import brute_force_contacts
from tracker.events import CLOSE, CONTACT_EVENT, OPEN, EventBatch

SCENE = sim.Scene(n_particles=100, box_width=8.0, fill_height=25.0)


def _fold(events):
    """Open contacts after applying the events in order; each must be a valid transition."""
    open_pairs = set()
    for e in events:
        pair = (int(e["i"]), int(e["j"]))
        if e["kind"] == OPEN:
            assert pair not in open_pairs
            open_pairs.add(pair)
        else:
            assert e["kind"] == CLOSE and pair in open_pairs
            open_pairs.remove(pair)
    return open_pairs


def _contact_set(s):
    return {(int(c["i"]), int(c["j"])) for c in s.contacts()}


def test_contacts_match_brute_force_and_events_fold_to_them():
    s = sim.Simulation.random(SCENE, seed=11, events=True)
    batches = []
    for _ in range(8):
        s.run(10000)
        batches.append(s.take_events().contact)
        current = _contact_set(s)
        assert current == brute_force_contacts(s.positions, SCENE)
    events = np.concatenate(batches)
    assert events.dtype == CONTACT_EVENT
    assert np.all(np.diff(events["step"]) >= 0)
    assert np.all((events["j"] < 0) | (events["j"] > events["i"]))
    assert np.any(events["j"] == -1) and np.any(events["j"] >= 0)
    assert _fold(events) == current
    assert len(current) > 100


def test_small_buffers_change_nothing(monkeypatch):
    ref = sim.Simulation.random(SCENE, seed=5, events=True)
    ref.run(60000)
    ref_events = ref.take_events()
    # No spare event rows (a flush every step or so) and one pair per disk (the list must grow).
    monkeypatch.setattr(simulation, "EVENT_ROWS", 0)
    monkeypatch.setattr(simulation, "PAIRS_PER_DISK", 1)
    got = []
    s = sim.Simulation.random(SCENE, seed=5, event_sink=got.append)
    s.run(60000)
    assert len(got) > 10
    got = EventBatch.concatenate(got)
    assert len(ref_events.support) > 100
    assert np.array_equal(got.contact, ref_events.contact) and np.array_equal(got.support, ref_events.support)
    assert np.array_equal(s.positions, ref.positions)
