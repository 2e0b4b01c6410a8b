"""Binary collisions against the analytic linear spring-dashpot (paper Eq. 2, DESIGN.md Sec. 2)."""
import numpy as np
import pytest

import sim

# A contact ends somewhere inside a step; how much of that last step's damping force acts
# depends on where, so a single collision's error jumps around with dt. Averaging over
# collisions started at evenly spread fractions of a step gives the expected error, which
# must fall with dt.
PHASES = 8


def _collide(scene, wall: bool, phase: float):
    """Restitution and contact duration of one head-on collision (relative speed 1)."""
    shift = phase * scene.dt * 0.5
    if wall:  # a disk flying at the left wall
        s = sim.Simulation(scene.replace(n_particles=1), [[1.0 - 2 * shift, 5.0]], [[-1.0, 0.0]], events=True)
    else:
        s = sim.Simulation(scene, [[9.0 + shift, 5.0], [11.0 - shift, 5.0]], [[0.5, 0.0], [-0.5, 0.0]], events=True)
    s.run(int(round(1.5 / scene.dt)))
    events = s.take_events().contact
    assert list(events["kind"]) == [1, 0], "exactly one contact opened and closed"
    v = s.velocities
    e = v[0, 0] if wall else v[1, 0] - v[0, 0]
    return e, (events["step"][1] - events["step"][0]) * scene.dt


def _mean_errors(scene, wall: bool, reduced_mass: float):
    e_exact, tc_exact = sim.restitution(scene, reduced_mass), sim.contact_duration(scene, reduced_mass)
    runs = np.array([_collide(scene, wall, k / PHASES) for k in range(PHASES)])
    return abs(runs[:, 0].mean() / e_exact - 1), abs(runs[:, 1].mean() / tc_exact - 1)


def test_analytic_values_are_the_papers(free_scene):
    # The paper quotes e_n = 0.058 (disk-disk, reduced mass m/2); the issue gives 4 digits.
    assert sim.restitution(free_scene, 0.5) == pytest.approx(0.0583, abs=5e-5)
    assert sim.contact_duration(free_scene, 0.5) == pytest.approx(0.00947, abs=5e-6)
    assert sim.restitution(free_scene, 1.0) == pytest.approx(0.184, abs=5e-4)


@pytest.mark.parametrize("wall,reduced_mass", [(False, 0.5), (True, 1.0)], ids=["disk-disk", "disk-wall"])
def test_restitution_and_duration_converge(free_scene, wall, reduced_mass):
    errors = [_mean_errors(free_scene.replace(dt=dt), wall, reduced_mass) for dt in (1e-4, 2.5e-5, 6.25e-6)]
    e_err, tc_err = zip(*errors)
    # At the paper's dt the velocity-Verlet dashpot loses a few percent of a small e_n in the
    # contact's last step (LAMMPS loses 5% the same way); 8% bounds it with margin.
    assert e_err[0] < 0.08
    # The duration is counted in whole steps: within one step of the exact value.
    assert tc_err[0] < free_scene.dt / sim.contact_duration(free_scene, reduced_mass)
    # A first-order error falls by 4 per factor 4 in dt; ask for at least a factor 2 each time.
    assert e_err[1] < e_err[0] / 2 and e_err[2] < e_err[1] / 2
    assert tc_err[2] < tc_err[0] / 2


def test_frictionless_head_on_keeps_spin_zero(free_scene):
    s = sim.Simulation(free_scene, [[9.0, 5.0], [11.0, 5.0]], [[0.5, 0.0], [-0.5, 0.0]])
    s.run(20000)
    # A head-on contact has no tangential velocity, so no torque may appear: exactly zero.
    assert np.all(s.spins == 0.0)
    assert np.all(s.velocities[:, 1] == 0.0)
