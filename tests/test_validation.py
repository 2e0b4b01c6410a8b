"""Bad scenes and flags get one clear line, from the API and from the command line."""
import json
import subprocess
import sys

import numpy as np
import pytest

import sim
from sim.scene import load_scene

GOOD = "n_particles = 20\nbox_width = 5.0\nfill_height = 10.0\n"

BAD = {
    "zero disks": ("[scene]\nn_particles = 0\n", "n_particles must be positive"),
    "negative disks": ("[scene]\nn_particles = -5\n", "n_particles must be positive"),
    "fractional disks": ("[scene]\nn_particles = 3.5\n", "n_particles must be an integer"),
    "zero stiffness": ("[scene]\nk_n = 0\n", "k_n must be positive"),
    "negative stiffness": ("[scene]\nk_n = -1e5\n", "k_n must be positive"),
    "zero dt": ("[scene]\ndt = 0\n", "dt must be positive"),
    "negative friction": ("[scene]\nmu = -0.1\n", "mu must not be negative"),
    "box narrower than a disk": ("[scene]\nbox_width = 0.5\n", "leaves no room for a disk"),
    "too many disks": ("[scene]\nn_particles = 5000\n", "do not fit the fill region"),
    "unknown key": ("[scene]\nfrictoin = 0.3\n", "unknown key 'frictoin' in [scene]"),
    "unknown table": ("[scen]\nmu = 0.3\n", "unknown key 'scen' in"),
    "coarse dt": ("[scene]\ndt = 0.01\n", "is beyond the stability limit"),
    "not a number": ('[scene]\ngamma_n = "high"\n', "gamma_n must be a number"),
    "tilt out of range": ("[scene]\ntilt_degrees = 120\n", "tilt_degrees must lie in"),
    "not toml": ("[scene\nmu = 0.3\n", "is not valid TOML"),
    "seed beyond int64": ("[scene]\nseed = 100000000000000000000\n", "seed must be below 2^63"),
    "absurd disk count": ("[scene]\nn_particles = 1000000000000\nfill_height = 1e300\n", "is more than 10,000,000"),
    "tilt not a number": ('[scene]\ntilt_degrees = "x"\n', "tilt_degrees must be a number"),
    # The placement grids the fill region (sim.scene.MAX_FILL_AREA): these reached numpy's
    # allocator, or a division by the underflowed moment of inertia, with a traceback.
    "huge box": ("[scene]\nbox_width = 1e308\n", "1e+308 x 100 is inf d^2"),
    "huge fill height": ("[scene]\nfill_height = 1e308\n", "13.91 x 1e+308 is inf d^2"),
    "vanishing diameter": ("[scene]\ndiameter = 1e-300\n", "for d = scene.diameter = 1e-300: more than 1e+08"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_scene_is_one_clear_line(tmp_path, name):
    text, expected = BAD[name]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(sim.ConfigError) as info:
        load_scene(path)
    message = str(info.value)
    assert expected in message and "\n" not in message


def test_coarse_dt_says_contact_time_and_safe_dt():
    with pytest.raises(sim.ConfigError) as info:
        sim.Scene(dt=0.01)
    message = str(info.value)
    safe = sim.max_stable_dt(sim.Scene())
    assert "contact time 0.00947" in message and f"dt <= {safe:.3g}" in message
    sim.Scene(dt=safe)  # the dt it names is accepted


def _arches(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "pipeline.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


@pytest.mark.parametrize("name", ["zero dt", "unknown key", "not toml"])
def test_cli_reports_bad_config_in_one_line(tmp_path, name):
    path = tmp_path / "bad.toml"
    path.write_text(BAD[name][0])
    out = _arches("deposit", "--config", str(path))
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and BAD[name][1] in out.stderr
    assert "Traceback" not in out.stderr


def test_a_config_that_is_not_text_is_one_line(tmp_path):
    path = tmp_path / "bin.toml"
    path.write_bytes(b"\xff\xfe\x00 binary")
    for command in ("deposit", "record"):
        out = _arches(command, "--config", str(path), "--out" if command == "record" else "--quiet",
                      *([str(tmp_path / "rec")] if command == "record" else []))
        assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
        assert "is not a UTF-8 text file (byte 0)" in out.stderr


def test_deposit_takes_an_experiment_file_and_says_when_a_bed_has_no_bulk(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text("name = \"tiny\"\n[scene]\nn_particles = 16\nbox_width = 5.0\nfill_height = 20.0\n"
                    "[protocol]\nkind = \"taps\"\nconstant_gammas = [1.0]\nconstant_taps = 2\n")
    out = _arches("deposit", "--config", str(path), "--quiet")
    assert out.returncode == 0, out.stderr
    assert "16 disks in a box 5.0 d wide" in out.stdout
    # Two layers of disks: no bulk band between the base and the surface, so no phi (nan).
    assert "packing fraction n/a (bed too shallow for the bulk band, see README)" in out.stdout


def test_a_deposit_that_never_settles_exits_non_zero(tmp_path):
    # Four disks without weight drift for good: the report said "NOT settled" and exited 0.
    path = tmp_path / "weightless.toml"
    path.write_text("[scene]\nn_particles = 4\nbox_width = 5.0\nfill_height = 3.0\ngravity = 0.0\ndt = 0.0003\n")
    out = _arches("deposit", "--config", str(path), "--quiet")
    assert out.returncode == 1 and "NOT settled: stopped at the time limit" in out.stdout, out.stderr


def test_cli_missing_file_and_bad_flags(tmp_path):
    for args, expected in [(("deposit", "--config", str(tmp_path / "none.toml")), "cannot read"),
                           (("deposit", "--seed", "x"), "invalid int value"),
                           (("deposit", "--seed", "-3"), "argument --seed: must not be negative"),
                           (("frobnicate",), "invalid choice"),
                           # The subcommand's help lists its flags; the top one pointed at arches --help.
                           (("replay", "x", "--bogus"), "unrecognized arguments: --bogus (see arches replay --help)"),
                           (("view", "x", "--taps", "-1:2"), "is written --flag=VALUE"),
                           (("bench", "--compare", str(tmp_path)), "is not an arches checkout"),
                           # An empty --out meant the default folder, silently.
                           (("record", "--taps", "1", "--out", ""), "argument --out: must not be empty"),
                           # An empty --config ran the paper's 512-disk deposit; /dev/zero was read until
                           # memory ran out.
                           (("record", "--config", ""), "argument --config: must not be empty"),
                           (("view", ""), "argument path: must not be empty"),  # was about an --out of ".rrd"
                           (("deposit", "--config", "/dev/zero"), "/dev/zero is longer than 1,000,000 bytes"),
                           (("view", str(tmp_path), "--out", str(tmp_path / "x.txt")), "a Rerun recording's name ends in .rrd"),
                           (("report", str(tmp_path)), "is not a recording (no manifest.json)")]:
        out = _arches(*args)
        assert out.returncode == 2 and out.stderr.count("\n") == 1 and expected in out.stderr, out.stderr


def test_version_and_an_output_folder_that_cannot_be_made(tmp_path):
    out = _arches("--version")
    assert out.returncode == 0 and out.stdout.startswith("arches ")
    # /proc refuses new folders with ENOENT: one line, not a traceback.
    out = _arches("record", "--taps", "1", "--out", "/proc/arches-test")
    assert out.returncode == 1 and out.stderr.count("\n") == 1 and "/proc/arches-test" in out.stderr, out.stderr


def test_record_takes_a_scene_file_as_deposit_does(tmp_path):
    # Scene keys at the top level: deposit took the file, record said "unknown table or key".
    path = tmp_path / "scene.toml"
    path.write_text("n_particles = 16\nbox_width = 5.0\nfill_height = 20.0\n")
    out = _arches("record", "--config", str(path), "--out", str(tmp_path / "r"), "--quiet")
    assert out.returncode == 0, out.stderr
    manifest = json.loads((tmp_path / "r" / "manifest.json").read_text())
    assert manifest["scene"]["n_particles"] == 16 and manifest["protocol"]["kind"] == "deposit"


def test_cli_reports_a_blow_up_in_one_line(tmp_path):
    path = tmp_path / "soft.toml"
    path.write_text(GOOD + "k_n = 10.0\n")  # springs so soft that the first impacts sink deep
    out = _arches("deposit", "--config", str(path), "--quiet")
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    assert "overlaps" in out.stderr and "more than scene.max_overlap" in out.stderr


@pytest.mark.parametrize("diameter", [1.0, 2.0])
def test_fast_impact_stops_with_step_disk_and_cause(free_scene, diameter):
    s = sim.Simulation(free_scene.replace(diameter=diameter), [[9.0, 5.0], [11.0, 5.0]],
                       [[600.0, 0.0], [-600.0, 0.0]])
    with pytest.raises(sim.SimulationError) as info:
        s.run(1000)
    message = str(info.value)
    assert message.startswith("step ") and "disk 0 overlaps disk 1 by" in message
    # The overlap is given in d, as the limit is: the state is that of the failing step.
    reported = float(message.split(" by ")[1].split(" d")[0])
    x = s.positions[:, 0]
    assert reported == pytest.approx((diameter - (x[1] - x[0])) / diameter, rel=1e-5)
    assert reported > free_scene.max_overlap


# The kernel tests the sum of a disk's position, velocity and spin: a nan and an infinity must
# both be caught (an infinite velocity is caught earlier, as an overlap, once the disk moves).
@pytest.mark.parametrize("name, index, value", [("_vel", (1, 0), np.nan), ("_omega", 1, np.inf)])
def test_non_finite_value_stops_with_step_and_disk(free_scene, name, index, value):
    s = sim.Simulation(free_scene, [[5.0, 5.0], [15.0, 5.0]])
    s.run(10)
    getattr(s, name)[index] = value  # what a diverging force would leave behind
    with pytest.raises(sim.SimulationError, match=r"^step 11: disk 1 has a non-finite"):
        s.run(10)


def test_positions_outside_the_box_are_refused(free_scene):
    with pytest.raises(sim.ConfigError, match="outside the box"):
        sim.Simulation(free_scene, [[-1.0, 5.0], [15.0, 5.0]])
    with pytest.raises(sim.ConfigError, match="non-finite"):
        sim.Simulation(free_scene, [[np.inf, 5.0], [15.0, 5.0]])


def test_demo_prints_what_it_measured(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(GOOD)
    out = _arches("deposit", "--config", str(path), "--quiet")
    assert out.returncode == 0, out.stderr
    for label in ("simulated time", "steps/s", "kinetic energy", "bed height", "packing fraction",
                  "coordination z"):
        assert label in out.stdout


def test_reference_toml_is_the_default_scene():
    from pathlib import Path

    path = Path(sim.__file__).parent / "scenes" / "reference.toml"
    assert load_scene(path) == sim.Scene() == sim.REFERENCE
    assert sim.Scene().k_s == pytest.approx(2.0 / 7.0 * 1e5)


def _damping_rates(scene, rows=12):
    """Largest eigenvalue of M^-1 D for the normal and the tangential dashpots of a
    triangular crystal patch (every disk-disk contact of a rows x rows patch, no walls)."""
    r, m, inertia = scene.radius, scene.mass, scene.inertia
    xy = np.array([(c + 0.5 * (k % 2), k * np.sqrt(3) / 2) for k in range(rows) for c in range(rows)])
    n = len(xy)
    normal, tangential = np.zeros((3 * n, 3 * n)), np.zeros((3 * n, 3 * n))
    for i in range(n):
        for j in range(i + 1, n):
            d = xy[i] - xy[j]
            if np.hypot(*d) < 1.001:
                u = d / np.hypot(*d)
                bn, bt = np.zeros(3 * n), np.zeros(3 * n)
                bn[3 * i:3 * i + 2], bn[3 * j:3 * j + 2] = u, -u
                bt[3 * i:3 * i + 2], bt[3 * j:3 * j + 2] = (-u[1], u[0]), (u[1], -u[0])
                bt[3 * i + 2] = bt[3 * j + 2] = -r  # v_t = (v_i - v_j).t - R (w_i + w_j)
                normal += scene.gamma_n * np.outer(bn, bn)
                tangential += scene.gamma_s * np.outer(bt, bt)
    w = np.tile([1 / np.sqrt(m), 1 / np.sqrt(m), 1 / np.sqrt(inertia)], n)
    return [np.linalg.eigvalsh(w[:, None] * a * w[None, :]).max() for a in (normal, tangential)]


def test_the_dt_limit_keeps_the_densest_beds_dashpots_stable():
    # An independent computation of what sim.scene.max_stable_dt assumes: the fastest damping
    # modes of the triangular crystal, the densest contact network of equal disks.
    scene = sim.Scene()
    rate_n, rate_t = _damping_rates(scene)
    assumed_n = 3 * scene.gamma_n / (0.5 * scene.mass)
    assumed_t = 4 * scene.gamma_s * (2 / scene.mass + 2 * scene.radius**2 / scene.inertia)
    # The assumed rates bound the patch's and are its infinite-lattice values: within 3%.
    assert rate_n <= assumed_n and rate_n > 0.97 * assumed_n
    assert rate_t <= assumed_t and rate_t > 0.97 * assumed_t
    dt = sim.max_stable_dt(scene)
    # Explicit stability: the predicted normal dashpot needs rate dt < 1, a half-step one < 2.
    assert rate_n * dt < 1 and rate_t * dt < 2
    half = sim.Scene(dashpot_velocity="half_step")
    assert rate_n * sim.max_stable_dt(half) < 2


def test_the_divisions_the_kernels_no_longer_check_are_refused_where_they_could_be_zero(free_scene):
    # The kernels compile with numba's error_model="numpy" (sim.jit): a zero divisor would give
    # inf or nan silently, so the two places where a user's input could make one refuse it.
    from sim.box import SineTap
    with pytest.raises(ValueError, match="angular frequency must be a positive number"):
        SineTap(amplitude=0.1, t_start=0.0, omega=0.0)
    with pytest.raises(sim.ConfigError, match="share a centre"):  # placed on one another
        sim.Simulation(free_scene, [[5.0, 5.0], [5.0, 5.0]])
    state = sim.Simulation(free_scene, [[5.0, 5.0], [15.0, 5.0]]).checkpoint()
    state["motion"] = np.array([1.0, 0.1, 0.0, 0.0])  # a tap of omega 0, as a damaged file could hold
    with pytest.raises(sim.ConfigError, match="checkpoint does not fit this scene: a tap's angular frequency"):
        sim.Simulation.from_checkpoint(free_scene, state)


def test_misuse_of_the_python_api_is_one_clear_error(tmp_path):
    # Found by a QA pass over the API: each of these crashed the interpreter, hung, ran on with
    # garbage or gave an error naming something else.
    small = sim.Scene(n_particles=64, box_width=8.0, fill_height=20.0)
    bed = sim.Simulation.random(small)
    bed.run(100)
    for key, value in (("n_left", 10**6), ("n_right", -(10**11)), ("pair_i", 1000), ("wall_touch", 7),
                       ("counters", -1), ("clock", np.nan)):
        state = bed.checkpoint()
        state[key] = np.full_like(state[key], value)
        with pytest.raises(sim.ConfigError, match="checkpoint does not fit"):  # n_left 10^6: a segfault
            sim.Simulation.from_checkpoint(small, state)
    x, y = np.array([1.0, 2.5, 4.0]), np.full(3, 0.5)
    with pytest.raises(sim.ConfigError, match=r"shape \(3, 2\)"):  # was reshaped into other disks
        sim.Simulation(small.replace(n_particles=3), np.array([x, y]))
    with pytest.raises(ValueError, match="check_every"):  # ran for ever
        bed.run_until(lambda s: False, max_steps=100, check_every=0)
    with pytest.raises(ValueError, match="progress_every"):  # ran for ever
        sim.Simulation.random(small, supports=True).run_until_settled(100, progress_every=0)
    with pytest.raises(ValueError, match="ke_per_disk"):  # nan switched the guard off: "settled"
        sim.Simulation.random(small, supports=True).run_until_settled(100, ke_per_disk=float("nan"))
    with pytest.raises(TypeError, match="n_steps must be an integer"):  # 10.7 ran 10 steps
        bed.run(10.7)
    with pytest.raises(ValueError, match="amplitude must be a finite number"):  # disks fell through the base
        sim.SineTap(amplitude=float("nan"), t_start=0.0)
    with pytest.raises(ValueError, match="before the simulation's time"):  # a silent no-op
        bed.set_box_motion(sim.SineTap.from_gamma(2.0, t_start=0.0))
    with pytest.raises(sim.ConfigError, match="placed overlapping left wall by 0.5 d"):  # step 1 blamed dt
        sim.Simulation(small.replace(n_particles=2), [[0.0, 3.0], [3.0, 3.0]])
    with pytest.raises(sim.ConfigError, match="spins must be zero"):  # kept, and the bed never settled
        sim.Simulation(small.replace(n_particles=1, rotation=False), [[2.5, 0.5]], spins=[1.0])
    # A parameter sweep by replace follows the paper's k_s = (2/7) k_n as the constructor does.
    assert sim.Scene().replace(k_n=1e6).k_s == sim.Scene(k_n=1e6).k_s
    assert sim.Scene(n_particles=np.int64(64)).n_particles == 64  # numpy integers are integers
    # A checkpoint taken before the first step continues bit for bit (its first step had no gravity).
    a = sim.Simulation(sim.Scene(n_particles=1, box_width=5.0), [[2.5, 5.0]])
    b = sim.Simulation.from_checkpoint(a.scene, a.checkpoint())
    a.run(10)
    b.run(10)
    assert np.array_equal(a.velocities, b.velocities) and np.array_equal(a.positions, b.positions)
    from pipeline.experiment import ExperimentError, run_experiment
    from pipeline.protocols import Experiment, Protocol

    with pytest.raises(ExperimentError, match="workers must be a positive integer"):
        run_experiment(Experiment(small, Protocol(kind="deposit", constant_gammas=())), str(tmp_path / "x"), workers=0)
    assert not (tmp_path / "x").exists()  # refused before a manifest was written
