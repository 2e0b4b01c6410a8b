"""`arches view`: the .rrd read back with rerun's own reader matches the tables."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest

import sim

rr = pytest.importorskip("rerun")
DATA = Path(__file__).parent / "data" / "small-64"


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "pipeline.cli", *args], capture_output=True, text=True, timeout=600)


def _column(store, entity, component):
    chunks = store.stream().filter(content=entity).to_chunks()
    table = pa.Table.from_batches([c.to_record_batch() for c in chunks if not c.is_static])
    table = table.sort_by("tap")
    return table["tap"].to_pylist(), table[component].to_pylist()


@pytest.fixture(scope="module")
def viewed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("view") / "small-64"
    shutil.copytree(DATA, folder)
    assert _cli("replay", str(folder)).returncode == 0
    out = _cli("view", str(folder), "--supports")
    assert out.returncode == 0, out.stderr
    return folder, rr.chunk.RrdReader(str(folder / "small-64.rrd")).store()


def test_entities_and_circles(viewed):
    folder, store = viewed
    schema = str(store.schema())
    for entity in ("/bed-000/disks", "/bed-000/arch_links", "/bed-000/box", "/bed-000/supports",
                   "/bed-000/undefined", "/metrics/bed-000/phi", "/metrics/bed-000/z_support"):
        assert entity in schema, entity
    assert "log_time" not in schema  # no wall-clock timeline
    taps, positions = _column(store, "/bed-000/disks", "Points2D:positions")
    assert taps == [0, 1, 2, 3] and all(len(p) == 64 for p in positions)
    particles = pd.read_parquet(folder / "tables" / "particles.parquet")
    for tap, pos in zip(taps, positions):
        xy = particles[particles["tap"] == tap][["x", "y"]].to_numpy()
        assert np.allclose(np.array(pos), xy, atol=1e-5)  # float32 in the recording


def test_arch_colours_and_links_match_the_arches_table(viewed):
    folder, store = viewed
    arches = pd.read_parquet(folder / "tables" / "arches.parquet")
    arches = arches[arches["criterion"] == "dynamic"]
    taps, classes = _column(store, "/bed-000/disks", "Points2D:class_ids")
    _, strips = _column(store, "/bed-000/arch_links", "LineStrips2D:strips")
    particles = pd.read_parquet(folder / "tables" / "particles.parquet")
    for tap, cls, links in zip(taps, classes, strips):
        rows = arches[arches["tap"] == tap].sort_values("arch")
        expected = np.zeros(64, int)
        for members in rows["members"]:
            expected[list(members)] = min(len(members), 5) - 1
        assert list(cls) == expected.tolist()
        assert [len(strip) for strip in links] == rows["size"].tolist()
        xy = particles[particles["tap"] == tap][["x", "y"]].to_numpy()
        for strip, members in zip(links, rows["members"]):
            assert np.allclose(np.array(strip), xy[list(members)], atol=1e-5)


def test_scalars_match_the_taps_table(viewed):
    folder, store = viewed
    taps_table = pd.read_parquet(folder / "tables" / "taps.parquet")
    for metric in ("phi", "z", "z_support", "arches_per_disk", "gamma"):
        taps, values = _column(store, f"/metrics/bed-000/{metric}", "Scalars:scalars")
        assert taps == taps_table["tap"].tolist()
        assert np.allclose([v[0] for v in values], taps_table[metric].to_numpy()), metric


def test_missing_or_foreign_input_is_one_line(tmp_path):
    out = _cli("view", str(tmp_path / "nothing"))
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "no such recording" in out.stderr
    (tmp_path / "x.mcap").write_bytes(b"not mcap at all")
    out = _cli("view", str(tmp_path / "x.mcap"))
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "not an MCAP file" in out.stderr
    assert list(tmp_path.glob("x.rrd*")) == []  # nothing half-written, so a rerun needs no --force
    out = _cli("view", str(DATA), "--taps", "5:2", "--out", str(tmp_path / "a.rrd"))
    assert out.returncode == 2 and "selects no tap" in out.stderr
    out = _cli("view", str(DATA), "--taps", "100:200", "--out", str(tmp_path / "b.rrd"))
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "selects no saved configuration" in out.stderr
    assert list(tmp_path.glob("b.rrd*")) == []
    out = _cli("view", str(DATA), "--out", str(tmp_path), "--force")
    assert out.returncode == 2 and "is a folder" in out.stderr


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the display variables are X's and Wayland's")
def test_spawn_without_a_display_says_how_to_open_the_file(tmp_path):
    # It started the viewer, which failed after arches had exited 0 without the "open it" line.
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    out = subprocess.run([sys.executable, "-m", "pipeline.cli", "view", str(DATA / "bed-000.mcap"), "--spawn",
                          "--taps", "0:2", "--out", str(tmp_path / "s.rrd")], capture_output=True, text=True,
                         timeout=600, env=env)
    assert out.returncode == 0, out.stderr
    assert f"open it with: rerun {tmp_path / 's.rrd'}" in out.stdout and "no display here" in out.stdout, out.stdout


def test_frames_every_k_steps_play_as_an_animation(tmp_path):
    import sim
    from pipeline.protocols import Protocol
    from pipeline.record import record_bed
    from pipeline.rerun_view import write_rrd

    scene = sim.Scene(n_particles=30, box_width=6.0, fill_height=12.0, seed=2)
    saved = record_bed(scene, tmp_path / "bed-000.mcap", gammas=(2.0,),
                       protocol=Protocol(kind="deposit", constant_gammas=(), frames_every=10_000))
    info = write_rrd(tmp_path / "bed-000.mcap", tmp_path / "anim.rrd")
    assert info["frames"] > 3 * len(saved)  # many frames inside the deposit and the tap
    store = rr.chunk.RrdReader(str(tmp_path / "anim.rrd")).store()
    chunks = store.stream().filter(content="/bed-000/box").to_chunks()
    table = pa.Table.from_batches([c.to_record_batch() for c in chunks if not c.is_static])
    times = np.array(table["sim_time"].to_pylist(), dtype="timedelta64[ns]").astype(np.int64)
    base = [strip[0][1][1] for strip in table["LineStrips2D:strips"].to_pylist()]
    assert np.all(np.diff(np.sort(times)) > 0)
    assert max(base) > 0.1  # the base is drawn where it was: up during the tap


def test_a_bed_keeps_its_number_in_the_recording(tmp_path):
    # The entity is named by the bed's number, as the tables name it, not by its place in the
    # list of logs given: bed 3 viewed alone is /bed-003.
    from pipeline.protocols import Protocol
    from pipeline.record import BedTask, run_bed, simple_schedule
    from pipeline.rerun_view import write_rrd

    scene = sim.Scene(n_particles=20, box_width=5.0, fill_height=10.0, seed=4)
    task = BedTask(str(tmp_path), 3, "deposit", scene, Protocol(kind="deposit", constant_gammas=()), simple_schedule(()))
    assert run_bed(task).status == "complete"
    write_rrd(task.log_path, tmp_path / "one.rrd")
    schema = str(rr.chunk.RrdReader(str(tmp_path / "one.rrd")).store().schema())
    assert "/bed-003/disks" in schema and "/bed-000" not in schema
