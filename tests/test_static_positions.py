"""`arches static`: measured positions in, arches out; bad files get one line."""
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from tracker import arches as A

# Two disks leaning on each other over two disks on the base, every neighbour 1.02 d away
# (a 2% gap, as measured positions have): the contact chord of each leaning disk is below it.
ARCH = "x,y\n2.0,0.5\n2.656,1.281\n3.660,1.104\n4.482,0.5\n"


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "pipeline.cli", "static", *args], capture_output=True,
                          text=True, timeout=300)


def test_static_command_finds_the_arch(tmp_path):
    path = tmp_path / "arch.csv"
    path.write_text(ARCH)
    out = _cli(str(path), "--box-width", "10", "--tolerance", "0.05", "--out", str(tmp_path / "res"))
    assert out.returncode == 0, out.stderr
    arches = pd.read_parquet(tmp_path / "res" / "tables" / "arches.parquet")
    particles = pd.read_parquet(tmp_path / "res" / "tables" / "particles.parquet")
    for criterion in ("random", "lowest"):
        rows = arches[arches["criterion"] == criterion]
        assert [list(m) for m in rows["members"]] == [[1, 2]]
    assert [list(a) for a in A.arches(particles["n_left"].to_numpy(), particles["n_right"].to_numpy())] == [[1, 2]]
    assert particles["contacts"].tolist() == [2, 2, 2, 2]  # disks 0 and 3 also touch the base
    again = _cli(str(path), "--box-width", "10", "--out", str(tmp_path / "res"))
    assert again.returncode == 2 and "use --force" in again.stderr


def test_parquet_input_with_diameters(tmp_path):
    xy = np.array([[2.0, 0.5], [2.656, 1.281], [3.660, 1.104], [4.482, 0.5]])
    pd.DataFrame({"x": xy[:, 0], "y": xy[:, 1], "diameter": [1.0] * 4}).to_parquet(tmp_path / "p.parquet")
    out = _cli(str(tmp_path / "p.parquet"), "--box-width", "10", "--out", str(tmp_path / "res"))
    assert out.returncode == 0, out.stderr


@pytest.mark.parametrize("text,message", [
    ("x,z\n1,2\n", "missing column 'y'"),
    ("x,y\n1.0,\n", "missing or non-finite value"),
    ("x,y\n2.0,0.5\n2.3,0.5\n", "overlap"),
    ("x,y\n-3.0,0.5\n", "left of the left wall"),
    ("x,y\n5.0,-2.0\n", "below the base"),
    ("x,y\n", "no disks"),
    ("x,y,x\n1.0,0.5,2.0\n", "the column 'x' appears more than once"),  # was a KeyError traceback
    # Arrow quotes the row it stopped at, which went to the terminal as raw bytes.
    (b"x,y\n1.0,0.5\n\xff\xfe,\x00\x01,\x80\x1b[2J\n", "not a readable CSV file (it is not text)"),
])
def test_bad_positions_are_one_clear_line(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    out = _cli(str(path), "--box-width", "10", "--out", str(tmp_path / "res"))
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and message in out.stderr, out.stderr
    assert "Traceback" not in out.stderr


def test_missing_file_and_bad_flags(tmp_path):
    out = _cli(str(tmp_path / "none.csv"), "--box-width", "10")
    assert out.returncode == 2 and "no such file" in out.stderr
    out = _cli(str(tmp_path / "none.csv"), "--box-width", "-1")
    assert out.returncode == 2 and "--box-width must be positive" in out.stderr
    positions = tmp_path / "pos.csv"
    positions.write_text("x,y\n1.0,0.5\n2.1,0.5\n")
    for flags, message in [(("--box-width", "1e309"), "--box-width must be positive and finite"),
                           (("--box-width", "5", "--diameter", "inf"), "--diameter must be positive and finite"),
                           (("--box-width", "5", "--seed", "-1"), "argument --seed: must not be negative"),
                           (("--box-width", "5", "--out", str(positions)), "is not a folder")]:
        out = _cli(str(positions), *flags)
        assert out.returncode == 2 and out.stderr.count("\n") == 1 and message in out.stderr, (flags, out.stderr)
    out = _cli(str(tmp_path), "--box-width", "5")
    assert out.returncode == 2 and "is a folder" in out.stderr
    # A recording's tables are replay's: static replaced two of its five, a set no report could read.
    (tmp_path / "rec" / "tables").mkdir(parents=True)
    (tmp_path / "rec" / "manifest.json").write_text("{}")
    out = _cli(str(positions), "--box-width", "5", "--out", str(tmp_path / "rec"), "--force")
    assert out.returncode == 2 and "is a recording, whose tables replay writes" in out.stderr, out.stderr
    assert not any((tmp_path / "rec" / "tables").iterdir())
    assert positions.read_text() == "x,y\n1.0,0.5\n2.1,0.5\n"


def test_a_simulated_beds_own_positions_are_accepted_with_its_own_contact_rule():
    # Settled disks overlap the walls and the base slightly, as they overlap each other; with
    # tolerance 0 the contacts are the simulator's own (overlap > 0), so they must be accepted
    # and give its contact count. They were refused: walls allowed only tolerance d.
    from pipeline.static_positions import static_contacts
    from sim import Scene
    from sim.simulation import Simulation

    scene = Scene(n_particles=60, box_width=6.0, fill_height=30.0, seed=4)
    bed = Simulation.random(scene, supports=True)
    assert bed.run_until_settled(2_000_000)
    xy = bed.positions
    assert (xy[:, 0] < scene.radius).any() or (xy[:, 1] < scene.radius).any()  # some do overlap
    keys = static_contacts(xy, np.full(len(xy), scene.diameter), scene.box_width, tolerance=0.0)
    assert len(keys) == len(bed.contacts())
    with pytest.raises(ValueError, match="left of the left wall"):  # beyond the 0.1 d allowed
        static_contacts(np.array([[0.39, 0.5]]), np.ones(1), 5.0, tolerance=0.0)
    static_contacts(np.array([[0.41, 0.5]]), np.ones(1), 5.0, tolerance=0.0)
