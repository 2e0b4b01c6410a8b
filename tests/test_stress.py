"""Stress tests of numerical stability, the quick ones (pipeline/bench_stress.py runs the long ones).

Small beds are driven to the extremes of the scene: dt at and beyond its limit, a tap at
Gamma 10, a drop from 100 d, dense and compressed crystals, near-zero and huge stiffness. Each
run must stay physical -- finite, every disk inside the box, overlaps bounded, energy bounded
(pipeline.bench_stress.state_violations and the energy caps) -- or stop with one clear line.
"""
import re
import subprocess
import sys

import numpy as np
import pytest

import sim
from conftest import brute_force_contacts
from pipeline.bench_stress import (OMEGA, SETTLED_HEIGHT_RATIO, VERLET_SLACK, crystal_motion, deposit_checked,
                                   energy, impact_overlap_bound, mean_height, settle_checked, state_violations,
                                   tap_checked, triangular_crystal, worst_overlap)

SMALL = sim.Scene(n_particles=32, box_width=6.0, fill_height=20.0, seed=2)
NEAR_LIMIT = 0.95  # of max_stable_dt: "just below the dt limit"


def _near_limit(scene: sim.Scene) -> sim.Scene:
    return scene.replace(dt=NEAR_LIMIT * sim.max_stable_dt(scene))


def _settled(scene: sim.Scene) -> sim.Simulation:
    bed = sim.Simulation.random(scene)
    check = deposit_checked(bed)
    assert check.settled and not check.problems, check.problems
    return bed


def _energy_of(scene: sim.Scene, positions: np.ndarray) -> float:
    """Gravity plus normal springs of disks at rest, by brute force (no tangential springs yet)."""
    springs = 0.0
    for i, j in brute_force_contacts(positions, scene):
        if j >= 0:
            overlap = scene.diameter - np.linalg.norm(positions[i] - positions[j])
        else:
            x, y = positions[i]
            overlap = scene.radius - {-1: y, -2: x, -3: scene.box_width - x}[j]
        springs += 0.5 * scene.k_n * overlap**2
    return scene.mass * scene.gravity * float(positions[:, 1].sum()) + springs


def _crystal_scene(positions: np.ndarray, width: float) -> sim.Scene:
    return sim.Scene(n_particles=len(positions), box_width=width, fill_height=20.0)


# -- dt at and beyond the limit --

@pytest.mark.parametrize("factor", [1.01, 2.0, 100.0])
def test_dt_beyond_the_limit_is_refused_in_one_line(factor):
    limit = sim.max_stable_dt(SMALL)
    with pytest.raises(sim.ConfigError) as info:
        SMALL.replace(dt=factor * limit)
    message = str(info.value)
    assert "\n" not in message
    assert "is beyond the stability limit" in message and f"dt <= {limit:.3g}" in message


def test_cli_record_refuses_dt_beyond_the_limit_in_one_line(tmp_path):
    config = tmp_path / "coarse.toml"
    dt = 1.5 * sim.max_stable_dt(SMALL)
    config.write_text(f"[scene]\nn_particles = 32\nbox_width = 6.0\nfill_height = 20.0\ndt = {dt!r}\n")
    out = subprocess.run([sys.executable, "-m", "pipeline.cli", "record", "--config", str(config),
                          "--out", str(tmp_path / "rec"), "--quiet"], capture_output=True, text=True, timeout=300,
                         check=False)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr, out.stderr
    assert "scene.dt" in out.stderr and "is beyond the stability limit" in out.stderr
    assert not (tmp_path / "rec").exists()  # refused before anything was recorded


def test_deposit_and_strong_tap_just_below_the_dt_limit():
    bed = _settled(_near_limit(SMALL))
    check = tap_checked(bed, 5.0)  # the paper's strongest constant Gamma (4.99)
    assert check.settled and not check.problems, check.problems


@pytest.mark.parametrize("fraction", [0.2, NEAR_LIMIT])
def test_a_resting_crystal_stays_at_rest(fraction):
    # Nothing moves a crystal at rest: what its first contacts stir decays at the dashpot rate
    # (~1e3 per sqrt(d/g)) to round-off (1e-11 at a fifth of the limit); 1e-6 keeps orders of
    # margin. A fifth: six dashpots on one disk are stable there even in the stricter scheme.
    spin, speed = crystal_motion(fraction)
    assert spin < 1e-6 and speed < 1e-6


# -- strong taps and high drops --

def test_tap_at_gamma_10_stays_physical_and_settles_again():
    bed = _settled(SMALL)
    start, height = energy(bed), mean_height(bed)
    check = tap_checked(bed, 10.0)
    assert check.settled and not check.problems, check.problems
    # The tap did throw the bed: at some sample it was higher than the box's own rise A.
    amplitude = 10.0 * SMALL.gravity / OMEGA**2
    assert check.peak_energy - start > SMALL.n_particles * SMALL.mass * SMALL.gravity * amplitude
    assert 1.0 / SETTLED_HEIGHT_RATIO < mean_height(bed) / height < SETTLED_HEIGHT_RATIO


def test_drop_from_100_d_stays_under_the_impact_bound():
    start = sim.Simulation.random(SMALL.replace(fill_height=100.0))
    bound = impact_overlap_bound(start)
    assert bound < SMALL.max_overlap  # a tighter check than the kernel's default limit
    # The kernel checks every overlap of every step against scene.max_overlap: set to the bound,
    # a deposit that completes never went beyond it.
    scene = start.scene.replace(max_overlap=bound / SMALL.diameter)
    bed = sim.Simulation(scene, start.positions, start.velocities)
    check = deposit_checked(bed)
    assert check.settled and not check.problems, check.problems
    assert np.all(bed.positions[:, 1] < 10.0)  # landed: 32 disks in a 6 d box stack ~6 rows high


# -- dense crystals --

@pytest.mark.parametrize("spacing, dt_fraction", [
    pytest.param(1.0, None, id="at contact"),
    pytest.param(0.99, None, id="1% compressed"),
    pytest.param(0.99, NEAR_LIMIT, id="1% compressed near the dt limit"),
])
def test_dense_crystal_relaxes_without_gaining_energy(spacing, dt_fraction):
    positions, width = triangular_crystal(6, 6, spacing)
    scene = _crystal_scene(positions, width)
    if dt_fraction is not None:
        scene = _near_limit(scene)
    bed = sim.Simulation(scene, positions)
    e0 = _energy_of(scene, positions)
    elastic = e0 - scene.mass * scene.gravity * positions[:, 1].sum()
    # The box is at rest: the energy may only fall, up to the Verlet oscillation. Sampled every
    # 200 steps: a compressed crystal springs apart within a few contact times (~100 steps).
    check = settle_checked(bed, round(100.0 / scene.dt), e0 + VERLET_SLACK * e0, every=200)
    assert check.settled and not check.problems, check.problems
    # The dashpots took the stored elastic energy: what is left is the resettled bed's gravity,
    # which cannot rise by more than a tenth of it (for 1% compression: a mean rise of 1.3 d,
    # where a loose pile of 6 rows is only ~0.5 d higher than the crystal).
    assert energy(bed) <= e0 - elastic + 0.1 * elastic + VERLET_SLACK * e0


# -- stiffness --

@pytest.fixture(scope="module")
def soft_stop():
    """A bed of near-zero stiffness (one layer alone sinks m g / k_n = 0.1 d, the overlap limit)
    and the message of the SimulationError that stopped its deposit."""
    bed = sim.Simulation.random(SMALL.replace(k_n=10.0))
    with pytest.raises(sim.SimulationError) as info:
        bed.run_until_settled(1_000_000)
    return bed, str(info.value)


def test_near_zero_stiffness_stops_cleanly_at_the_overlap_limit(soft_stop):
    bed, message = soft_stop
    assert "\n" not in message and "overlaps" in message and "more than scene.max_overlap" in message
    limit = SMALL.max_overlap * SMALL.diameter
    vel = bed.velocities
    assert np.isfinite(bed.positions).all() and np.isfinite(vel).all()
    # Caught at the first step beyond the limit: one step deepens a contact by at most the
    # relative speed of two disks (twice the fastest) times dt.
    reach = 2.0 * np.sqrt((vel**2).sum(axis=1)).max() * SMALL.dt
    assert limit < worst_overlap(bed) <= limit + reach


def test_huge_stiffness_is_refused_at_the_default_dt():
    with pytest.raises(sim.ConfigError, match=r"scene\.dt = 0\.0001 is beyond the stability limit.*dt <= 7\.02e-06"):
        SMALL.replace(k_n=1e9, k_s=None)


def test_huge_stiffness_at_a_resolving_dt_runs_stably():
    bed = _settled(SMALL)
    # 10^4 times stiffer (k_s follows as (2/7) k_n), at a dt that resolves it: 0.9 of 7e-6.
    stiff = SMALL.replace(k_n=1e9, k_s=None, dt=1e-9)
    stiff = stiff.replace(dt=0.9 * sim.max_stable_dt(stiff))
    # The settled overlaps (~1e-4 d) suddenly hold 10^4 times the elastic energy: the bed
    # springs apart, a violent start at a dt 15 times smaller than the paper's.
    hard = sim.Simulation.from_checkpoint(stiff, bed.checkpoint())
    e0 = energy(hard)
    # The release is violent: more than m g d per disk (1.4 here, 1.4e-4 at k_n = 1e5).
    assert e0 - energy(bed) > SMALL.n_particles * SMALL.mass * SMALL.gravity
    for _ in range(10):
        hard.run(400)
        assert not state_violations(hard)
        assert energy(hard) <= e0 * (1.0 + VERLET_SLACK)  # no work is done on the bed


# -- what the stress runs showed once --

def test_a_new_simulation_reports_its_contacts():
    positions, width = triangular_crystal(6, 6, 0.99)
    scene = _crystal_scene(positions, width)
    bed = sim.Simulation(scene, positions)
    pairs = {(i, j) for i, j in brute_force_contacts(positions, scene) if j >= 0}
    assert np.count_nonzero(bed.contacts()["j"] >= 0) == len(pairs)
    assert bed.potential_energy() == pytest.approx(_energy_of(scene, positions), rel=1e-12)


def test_the_overlap_message_shows_an_overlap_beyond_the_limit(soft_stop):
    _, message = soft_stop
    assert float(re.search(r" by (\S+) d,", message).group(1)) > SMALL.max_overlap
