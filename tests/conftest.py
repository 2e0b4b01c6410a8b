from pathlib import Path

import numpy as np
import pytest

import sim


@pytest.fixture
def free_scene():
    """Two-disk scene without gravity in a wide box, for collisions."""
    return sim.Scene(n_particles=2, box_width=20.0, gravity=0.0, velocity_std=0.0, fill_height=10.0)


def single_disk_scene(**changes):
    base = dict(n_particles=1, box_width=100.0, velocity_std=0.0, fill_height=10.0)
    base.update(changes)
    return sim.Scene(**base)


def resting_on_base(scene, x=5.0):
    """A disk placed at its static overlap m g / k_n on the base, at rest."""
    y = scene.radius - scene.mass * scene.gravity / scene.k_n
    return sim.Simulation(scene, [[x, y]])


def brute_force_contacts(positions, scene, box_y=0.0):
    """All contacts by an O(N^2) search: set of (i, j), j < 0 for walls (tracker codes)."""
    out = set()
    n = len(positions)
    d = scene.diameter
    diff = positions[:, None, :] - positions[None, :, :]
    dist = np.sqrt((diff**2).sum(-1))
    for i in range(n):
        for j in range(i + 1, n):
            if dist[i, j] < d:
                out.add((i, j))
        x, y = positions[i]
        if y - box_y < scene.radius:
            out.add((i, -1))
        if x < scene.radius:
            out.add((i, -2))
        if scene.box_width - x < scene.radius:
            out.add((i, -3))
    return out


@pytest.fixture(scope="session")
def reference_log(tmp_path_factory):
    """A real 512-disk deposit and two taps (Gamma 1 and 3) of the paper's scene, logged."""
    from pipeline.record import record_bed

    path = tmp_path_factory.mktemp("reference") / "bed-000.mcap"
    saved = record_bed(sim.Scene(seed=4), path, gammas=(1.0, 3.0))
    return path, saved


def child_processes(pid: int) -> list[int]:
    """Processes whose parent is pid (Linux /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def mutual_pair_count_any_side(n_left, n_right) -> int:
    """Mutually stable pairs by the bare definition (j supports i and i supports j, any sides):
    an oracle for tracker.arches.mutual_pairs, which takes i's right support only."""
    n_left, n_right = np.asarray(n_left), np.asarray(n_right)
    pairs = set()
    for i in range(len(n_left)):
        for j in (n_left[i], n_right[i]):
            if j >= 0 and i in (n_left[j], n_right[j]):
                pairs.add((min(i, j), max(i, j)))
    return len(pairs)
