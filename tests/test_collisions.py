"""Binary collisions against the analytic linear spring-dashpot (paper Eq. 2, DESIGN.md Sec. 2)."""
import numpy as np
import pytest

import sim
from pipeline.accuracy import restitution_error

def test_analytic_values_are_the_papers(free_scene):
    # The paper quotes e_n = 0.058 (disk-disk, reduced mass m/2); the issue gives 4 digits.
    assert sim.restitution(free_scene, 0.5) == pytest.approx(0.0583, abs=5e-5)
    assert sim.contact_duration(free_scene, 0.5) == pytest.approx(0.00947, abs=5e-6)
    assert sim.restitution(free_scene, 1.0) == pytest.approx(0.184, abs=5e-4)


WALLS = pytest.mark.parametrize("wall,reduced_mass", [(False, 0.5), (True, 1.0)], ids=["disk-disk", "disk-wall"])


@WALLS
def test_half_step_dashpot_converges_at_first_order(free_scene, wall, reduced_mass):
    scene = free_scene.replace(dashpot_velocity="half_step")
    errors = [restitution_error(scene.replace(dt=dt), wall) for dt in (1e-4, 2.5e-5, 6.25e-6)]
    e_err, tc_err = zip(*errors)
    # A dashpot that sees the half-step velocity acts on a mass lighter by gamma dt / 2, which
    # costs 7% of the small e_n at the paper's dt (LAMMPS loses 5% the same way); 8% bounds it.
    assert e_err[0] < 0.08
    # The duration is counted in whole steps: within one step of the exact value.
    assert tc_err[0] < free_scene.dt / sim.contact_duration(free_scene, reduced_mass)
    # A first-order error falls by 4 per factor 4 in dt; ask for at least a factor 2 each time.
    assert e_err[1] < e_err[0] / 2 and e_err[2] < e_err[1] / 2
    assert tc_err[2] < tc_err[0] / 2


@WALLS
def test_predicted_dashpot_meets_the_restitution_target(free_scene, wall, reduced_mass):
    e_paper, tc_paper = restitution_error(free_scene, wall)  # the default: predicted, dt = 1e-4
    # The target: under 1% of e_n at the paper's dt, without a smaller step (measured
    # 0.06% disk-disk, 0.28% disk-wall; what is left comes from where in a step a contact ends).
    assert e_paper < 0.01
    assert tc_paper < free_scene.dt / sim.contact_duration(free_scene, reduced_mass)
    # Second order in the bulk of the contact: a step three times longer is still more accurate
    # than the half-step dashpot at the paper's dt (measured 3.5% against 7.2% disk-disk).
    e_coarse, _ = restitution_error(free_scene.replace(dt=3e-4), wall)
    e_half, _ = restitution_error(free_scene.replace(dashpot_velocity="half_step"), wall)
    assert e_coarse < e_half


def test_frictionless_head_on_keeps_spin_zero(free_scene):
    s = sim.Simulation(free_scene, [[9.0, 5.0], [11.0, 5.0]], [[0.5, 0.0], [-0.5, 0.0]])
    s.run(20000)
    # A head-on contact has no tangential velocity, so no torque may appear: exactly zero.
    assert np.all(s.spins == 0.0)
    assert np.all(s.velocities[:, 1] == 0.0)


def test_oblique_disk_disk_impact_conserves_momentum_and_nearly_angular_momentum(free_scene):
    # Two equal disks meet off-centre (impact parameter 0.5 d) without gravity: friction spins
    # both the same way (each torque is -R F_t). Pair forces are equal and opposite, so the
    # momentum is kept to rounding. The torques use R, not half the centre distance, so the
    # angular momentum about the origin changes by at most the peak overlap (undamped:
    # v_n sqrt(m_eff / k_n)) times the tangential impulse (I w / R from the final spins): 6e-4
    # here, 1.3e-4 measured; a torque of the wrong sign on one disk would change it by 2 I w = 0.16.
    sc = free_scene
    s = sim.Simulation(sc, [[8.0, 5.0], [11.0, 5.5]], [[1.0, 0.0], [-1.0, 0.0]])

    def angular_momentum():
        p, v = s.positions, s.velocities
        return float(np.sum(sc.mass * (p[:, 0] * v[:, 1] - p[:, 1] * v[:, 0])) + sc.inertia * s.spins.sum())

    before = angular_momentum()
    s.run(30000)
    assert len(s.contacts()) == 0  # the disks have separated
    assert np.abs(s.velocities.sum(axis=0)).max() < 1e-12
    spins = s.spins
    assert spins[0] == spins[1] and spins[0] > 0.3  # friction acted, on both alike
    v_n = 2.0 * np.sqrt(1 - 0.5**2)  # the approach speed along the normal at contact
    bound = v_n * np.sqrt(0.5 * sc.mass / sc.k_n) * sc.inertia * abs(spins[0]) / sc.radius
    assert abs(angular_momentum() - before) < bound
