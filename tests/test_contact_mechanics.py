"""A single disk on the base and the walls: statics, rolling, sliding, a moving box."""
import math

import numpy as np
import pytest

import sim
from conftest import resting_on_base, single_disk_scene


def test_resting_overlap_is_mg_over_kn():
    scene = single_disk_scene()
    s = sim.Simulation(scene, [[5.0, 0.6]])  # dropped from 0.1 d above its rest height
    s.run(50000)
    overlap = scene.radius - s.positions[0, 1]
    # Static equilibrium k_n xi = m g; the bounce decays as exp(-150 t), gone after t = 5.
    assert overlap == pytest.approx(scene.mass * scene.gravity / scene.k_n, rel=1e-9)
    (c,) = s.contacts()
    assert c["j"] == -1 and c["f_n"] == pytest.approx(scene.mass * scene.gravity, rel=1e-9)


def test_sliding_disk_ends_rolling_at_two_thirds():
    scene = single_disk_scene()
    y = scene.radius - scene.mass * scene.gravity / scene.k_n
    s = sim.Simulation(scene, [[5.0, y]], [[1.0, 0.0]])
    s.run(40000)  # sliding stops after v0 / (3 mu g) = 0.67; the spring then relaxes
    vx, omega = s.velocities[0, 0], s.spins[0]
    # Angular momentum about the contact point is conserved exactly by the kicks (friction
    # is the only horizontal force and acts at that point): v = v0 / (1 + I / (m R^2)).
    assert vx == pytest.approx(2.0 / 3.0, rel=1e-6)
    assert vx + omega * scene.radius == pytest.approx(0.0, abs=1e-6)  # rolling: no slip


def test_tangential_spring_and_dashpot_follow_the_damped_oscillator():
    # A disk resting on the base is given a small horizontal speed v0: the contact sticks
    # (gamma_s v0 = 0.4 of mu m g at the start, less after), and the spring zeta obeys
    # m_eff zeta'' = -k_s zeta - gamma_s zeta', zeta'(0) = -v0 (zeta' = v_t = -v_x - R omega),
    # with 1/m_eff = 1/m + R^2/I (the force moves the disk and turns it). The tangential
    # dashpot sees the half-step velocity, which lags by dt/2 and makes the mass lighter by
    # gamma_s dt/2 (README, Integration): with that, the rest of the error is second order
    # (2.6e-4 of the peak measured); without it 3%, and gamma_s 1.25x too large gives 16%.
    scene = single_disk_scene()
    v0 = 1e-3
    s = sim.Simulation(scene, [[5.0, scene.radius - scene.mass * scene.gravity / scene.k_n]], [[v0, 0.0]])
    times, zetas = [], []
    for _ in range(200):  # the slow root decays as exp(-160 t): 200 steps see most of it
        s.run(1)
        (c,) = s.contacts()
        times.append(s.time)
        zetas.append(c["zeta"])
    m_eff = 1.0 / (1.0 / scene.mass + scene.radius**2 / scene.inertia) - scene.gamma_s * scene.dt / 2
    root = math.sqrt(scene.gamma_s**2 - 4 * m_eff * scene.k_s)  # overdamped at the paper's values
    s1, s2 = (-scene.gamma_s + root) / (2 * m_eff), (-scene.gamma_s - root) / (2 * m_eff)
    t = np.array(times)
    exact = -v0 * (np.exp(s1 * t) - np.exp(s2 * t)) / (s1 - s2)
    assert np.max(np.abs(np.array(zetas) - exact)) < 2e-3 * np.max(np.abs(exact))


@pytest.mark.parametrize("theta_deg", [20.0, 45.0, 60.0, 75.0])
def test_incline_rolls_or_slides(theta_deg):
    scene = single_disk_scene(tilt_degrees=theta_deg)
    theta = math.radians(theta_deg)
    s = resting_on_base(scene, x=2.0)
    s.run(5000)  # let the contact spring take the tangential load
    t1, v1 = s.time, s.velocities[0, 0]
    s.run(20000)
    accel = (s.velocities[0, 0] - v1) / (s.time - t1)
    if math.tan(theta) < 3 * scene.mu:
        expected = 2.0 / 3.0 * math.sin(theta)
    else:
        expected = math.sin(theta) - scene.mu * math.cos(theta)
    # Both are steady states of the contact; the transient of the spring has decayed.
    assert accel == pytest.approx(expected, rel=1e-4)


def test_moving_base_carries_a_resting_disk():
    scene = single_disk_scene()
    s = resting_on_base(scene)
    tap = sim.SineTap.from_gamma(0.5, t_start=s.time + 0.01)  # Gamma < 1: never lifts off for good
    s.set_box_motion(tap)
    w, m, k = tap.omega, scene.mass, scene.k_n
    gaps = []
    while s.time < tap.t_end + 0.2:
        s.run(100)
        tau = s.time - tap.t_start
        # The tap starts with a jump of the box velocity to A w: the disk bounces and lands
        # again; after 0.5 the bounce has died out (exp(-150 t) once back in contact).
        if 0.5 < tau < math.pi / w:
            accel = -tap.amplitude * w**2 * math.sin(w * tau)
            jerk = -tap.amplitude * w**3 * math.cos(w * tau)
            # k xi + gamma_n xi' = m (g + y''), solved to first order in gamma_n / k_n.
            overlap = m * (scene.gravity + accel) / k - scene.gamma_n * m * jerk / k**2
            gaps.append(s.positions[0, 1] - s.box_height - (scene.radius - overlap))
    # The next correction is of order (gamma_n / k_n)^2 m y'''' ~ 1e-13 d, and the overlap
    # itself is 1e-5 d: 1e-10 d checks the first-order law without being near round-off.
    assert len(gaps) > 100 and np.max(np.abs(gaps)) < 1e-10
    assert s.box_height == 0.0


def test_moving_side_wall_drags_a_disk_by_friction():
    # Gravity turned 90 degrees presses the disk against the left wall with m g; the wall's
    # friction is the only vertical force, so m v_y and I omega / R grow together exactly,
    # and once the contact sticks its point moves with the wall: v_y = v_wall / 3.
    scene = single_disk_scene(tilt_degrees=-90.0, box_width=5.0)
    x = scene.radius - scene.mass * scene.gravity / scene.k_n
    s = sim.Simulation(scene, [[x, 3.0]])
    tap = sim.SineTap.from_gamma(0.3, t_start=0.01)
    s.set_box_motion(tap)
    lags, invariant, heights = [], [], []
    while s.time < tap.t_end - 0.01:
        s.run(100)
        heights.append(s.positions[0, 1])
        v_y, omega = s.velocities[0, 1], s.spins[0]
        invariant.append(scene.mass * v_y * scene.radius + scene.inertia * omega)
        if s.time > tap.t_start + 0.3:  # the jump of the wall speed at the start slips first
            lags.append(v_y - s.box_velocity / 3.0)
    assert max(heights) > 3.0 + 0.2 * tap.amplitude  # it did ride up with the wall
    # Friction acts at the contact, R from the centre, on both v_y and omega alike: the
    # invariant is zero up to round-off of the sums (1e-12 of m v R ~ 0.01).
    assert np.max(np.abs(invariant)) < 1e-12
    # While sticking, the spring's creep v_t ~ d(F_t)/dt / k_s is of order 1e-5 sqrt(g d).
    assert np.max(np.abs(lags)) < 1e-4
