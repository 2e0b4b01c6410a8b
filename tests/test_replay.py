"""Logs replay to the simulator's own digests, survive truncation, and refuse what they are not."""
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import sim
from pipeline import log_schema as S
from pipeline.log_reader import LogError, LogReader
from pipeline.log_writer import LogWriter
from pipeline.protocols import Protocol
from pipeline.record import record_bed
from pipeline.replay import replay_log

DATA = Path(__file__).parent / "data"
SMALL = sim.Scene(n_particles=64, box_width=8.0, fill_height=20.0, seed=1)


def test_replay_reproduces_every_digest(reference_log):
    path, saved = reference_log
    result = replay_log(path)
    assert [t.tap for t in result.taps] == [s.tap for s in saved] == [0, 1, 2]
    assert result.ok and not result.truncated and result.events > 10_000
    assert [t.state.digest() for t in result.taps] == [s.digest for s in saved]


def test_truncated_logs_replay_their_complete_taps_or_fail_in_one_line(reference_log):
    path, saved = reference_log
    full = replay_log(path)
    data = path.read_bytes()
    rng = np.random.default_rng(12)
    cuts = sorted(rng.integers(0, len(data), 100).tolist())
    outcomes = {"replayed": 0, "refused": 0}
    for k, cut in enumerate(cuts):
        part = path.parent / f"cut-{k}.mcap"
        part.write_bytes(data[:cut])
        try:
            result = replay_log(part)
        except LogError as exc:
            # Only a cut inside the file's first chunk (which holds /run) may be refused.
            assert "\n" not in str(exc) and cut < saved[0].log_offset
            outcomes["refused"] += 1
            continue
        finally:
            part.unlink()
        complete = sum(s.log_offset <= cut for s in saved)
        assert len(result.taps) >= complete
        assert result.truncated or cut == len(data)
        for got, want in zip(result.taps, full.taps):
            assert got.digest_ok and got.state.digest() == want.state.digest()
        outcomes["replayed"] += 1
    assert outcomes["replayed"] > 50


def test_committed_small_log_still_replays():
    result = replay_log(DATA / "small-64" / "bed-000.mcap")
    assert result.run["format_version"] == 1 and result.run["scene"]["n_particles"] == 64
    assert len(result.taps) == 4 and result.ok and not result.truncated
    assert DATA.joinpath("small-64", "bed-000.mcap").stat().st_size < 1_000_000


def test_newer_format_is_refused_clearly(tmp_path, monkeypatch):
    monkeypatch.setattr(S, "FORMAT_VERSION", 99)
    with LogWriter(tmp_path / "new.mcap", {"scene": {}, "protocol": {}, "seed": 0}):
        pass
    monkeypatch.undo()
    with pytest.raises(LogError, match="format version 99 is newer than this arches reads"):
        LogReader(tmp_path / "new.mcap")


def test_foreign_files_are_refused_clearly(tmp_path):
    (tmp_path / "noise.mcap").write_bytes(np.random.default_rng(1).bytes(5000))
    with pytest.raises(LogError, match="not an MCAP file"):
        LogReader(tmp_path / "noise.mcap")
    from mcap.writer import Writer

    with open(tmp_path / "other.mcap", "wb") as f:
        w = Writer(f)
        w.start()
        channel = w.register_channel("/camera", "json", w.register_schema("x", "jsonschema", b"{}"))
        w.add_message(channel, 0, b"{}", 0)
        w.finish()
    with pytest.raises(LogError, match="not an arches log"):
        LogReader(tmp_path / "other.mcap")
    with pytest.raises(LogError, match="no such log file"):
        LogReader(tmp_path / "missing.mcap")


def _with_run(source: Path, target: Path, edit) -> Path:
    """A copy of an arches log whose /run message is edited (a crafted or damaged log)."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(source, "rb") as f, open(target, "wb") as g:
        writer = Writer(g)
        writer.start()
        schemas, channels = {}, {}
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding,
                                                               schemas[schema.id])
            data = message.data
            if channel.topic == S.RUN:
                run = json.loads(data)
                edit(run)
                data = json.dumps(run).encode()
            writer.add_message(channels[channel.id], message.log_time, data, message.publish_time)
        writer.finish()
    return target


def test_a_run_message_without_a_valid_scene_or_version_is_one_line(tmp_path):
    log = DATA / "small-64" / "bed-000.mcap"
    for edit, message in [(lambda run: run.pop("scene"), "holds no scene table"),
                          (lambda run: run["scene"].update(n_particles=-3), "n_particles must be a positive integer"),
                          (lambda run: run["scene"].update(box_width="wide"), "box_width must be a positive number"),
                          (lambda run: run.update(format_version="1"), "gives no integer format_version")]:
        crafted = _with_run(log, tmp_path / "crafted.mcap", edit)
        with pytest.raises(LogError, match=message) as info:
            replay_log(crafted)
        assert "\n" not in str(info.value)


def test_unsettled_tap_is_flagged_and_the_run_goes_on(tmp_path):
    protocol = Protocol(kind="deposit", max_tap_steps=5_000)  # far too few steps to settle a deposit
    saved = record_bed(SMALL, tmp_path / "bed.mcap", gammas=(1.0,), protocol=protocol)
    assert [s.settled for s in saved] == [False, False]
    result = replay_log(tmp_path / "bed.mcap")
    assert [t.settled for t in result.taps] == [False, False] and result.ok


def test_checkpoint_in_the_log_continues_the_bed_bit_for_bit(tmp_path):
    saved = record_bed(SMALL, tmp_path / "bed.mcap")
    reader = LogReader(tmp_path / "bed.mcap")
    (checkpoint,) = [v for topic, _, v in reader.messages() if topic == S.CHECKPOINT]
    state = {name: checkpoint[name] for name, _ in S.CHECKPOINT_ARRAYS}
    resumed = sim.Simulation.from_checkpoint(SMALL, state)
    direct = sim.Simulation.random(SMALL)
    direct.run_until_settled(3_000_000)
    assert direct.step == saved[0].step == resumed.step
    for s in (resumed, direct):
        s.set_box_motion(sim.SineTap.from_gamma(2.0, t_start=s.time))
        s.run(30_000)
    for name in ("positions", "velocities", "spins", "angles", "n_left", "n_right"):
        assert np.array_equal(getattr(resumed, name), getattr(direct, name)), name


def _rerun():
    exe = Path(sys.executable).parent / "rerun"
    return str(exe) if exe.exists() else shutil.which("rerun")


@pytest.mark.skipif(_rerun() is None, reason="rerun-sdk is not installed")
def test_rerun_mcap_info_lists_every_topic():
    out = subprocess.run([_rerun(), "mcap", "info", str(DATA / "small-64" / "bed-000.mcap")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    for topic in S.TOPICS:
        assert topic in out.stdout


def test_bulk_messages_are_standard_protobuf():
    """Decode our bytes with the protobuf runtime, from the schema stored in the log."""
    pytest.importorskip("google.protobuf")
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    pool = descriptor_pool.DescriptorPool()
    for f in descriptor_pb2.FileDescriptorSet.FromString(S.DESCRIPTORS).file:
        pool.Add(f)
    rng = np.random.default_rng(3)
    values = {"step": rng.integers(0, 1 << 40, 50), "kind": rng.integers(0, 2, 50),
              "i": rng.integers(0, 512, 50), "j": rng.integers(-3, 512, 50)}
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName("arches.v1.ContactEvents"))
    msg = cls.FromString(S.CONTACT_EVENTS.encode(values))
    for name, v in values.items():
        assert list(getattr(msg, name)) == v.tolist()
    frame_cls = message_factory.GetMessageClass(pool.FindMessageTypeByName("arches.v1.Frame"))
    frame = frame_cls(tap=3, step=99, time=0.5, box_y=0.0, x=[1.5, 2.5], y=[0.5, 1.0], angle=[0, 0],
                      vx=[0, 0], vy=[0, 0], omega=[0, 1e-3])
    back = S.FRAME.decode(frame.SerializeToString())
    assert back["tap"] == 3 and back["step"] == 99 and back["x"].tolist() == [1.5, 2.5]
    assert back["omega"].tolist() == [0, 1e-3]


def _arches(*args):
    return subprocess.run([sys.executable, "-m", "pipeline.cli", *args], capture_output=True, text=True,
                          timeout=600)


def test_cli_record_and_replay(tmp_path):
    config = tmp_path / "small.toml"
    config.write_text("[scene]\nn_particles = 40\nbox_width = 6.0\nfill_height = 15.0\n")
    out = tmp_path / "rec"
    made = _arches("record", "--config", str(config), "--taps", "1", "--gamma", "2", "--out", str(out), "--quiet")
    assert made.returncode == 0, made.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["beds"][0]["status"] == "complete" and manifest["beds"][0]["taps"] == 2
    again = _arches("record", "--config", str(config), "--out", str(out), "--quiet")
    assert again.returncode == 2 and "use --force" in again.stderr and again.stderr.count("\n") == 1
    replayed = _arches("replay", str(out))
    assert replayed.returncode == 0, replayed.stderr
    assert "every digest matches" in replayed.stdout and replayed.stdout.count("digest ok") == 2
    # The tables are the user's now: a second replay replaces them only with --force, and says so
    # before it replays; --no-tables only checks.
    tables = {p.name: p.read_bytes() for p in (out / "tables").iterdir()}
    again = _arches("replay", str(out), "--no-static")
    assert again.returncode == 2 and again.stderr.count("\n") == 1 and "use --force" in again.stderr
    assert again.stdout == "" and {p.name: p.read_bytes() for p in (out / "tables").iterdir()} == tables
    assert _arches("replay", str(out), "--no-tables").returncode == 0
    assert _arches("replay", str(out), "--force").returncode == 0
    assert {p.name: p.read_bytes() for p in (out / "tables").iterdir()} == tables  # deterministic
    (tmp_path / "junk.mcap").write_bytes(b"hello")
    bad = _arches("replay", str(tmp_path / "junk.mcap"))
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "not an MCAP file" in bad.stderr
    (tmp_path / "empty.mcap").write_bytes(b"")
    empty = _arches("replay", str(tmp_path / "empty.mcap"))
    assert empty.returncode == 2 and "the file is empty" in empty.stderr


def test_a_digest_mismatch_says_that_no_tables_were_written(tmp_path, monkeypatch, capsys):
    # In-process, with one saved configuration's digest made wrong as the replay reports it.
    import pipeline.replay
    import pipeline.tables  # imported first: imported under the patch, it kept the spoiled replay_log for good
    from pipeline import cli

    real = pipeline.replay.replay_log

    def spoiled(path, on_tap=None, **kw):
        def wrong(t):
            t.digest_ok = t.tap != 1
            on_tap(t)
        result = real(path, on_tap=wrong, **kw)
        result.taps[1].digest_ok = False
        return result

    monkeypatch.setattr(pipeline.replay, "replay_log", spoiled)
    folder = tmp_path / "small-64"
    shutil.copytree(DATA / "small-64", folder)
    assert cli.main(["replay", str(folder)]) == 1
    out, err = capsys.readouterr()
    assert "DIGEST MISMATCH" in out and "1 digest differs" in out
    assert err.count("\n") == 1 and "no tables written" in err
    assert not (folder / "tables").exists()


def test_a_closed_output_is_one_line_not_a_traceback():
    # `arches replay ... | head -1`: the reader has gone when replay writes; once, a traceback.
    # The read end is closed before the start, so that the first write already meets it.
    import os

    read, write = os.pipe()
    os.close(read)
    try:
        out = subprocess.run([sys.executable, "-m", "pipeline.cli", "replay", "--no-tables", str(DATA / "small-64")],
                             stdout=write, stderr=subprocess.PIPE, text=True, timeout=120)
    finally:
        os.close(write)
    assert out.returncode == 1 and out.stderr == "arches: error: the output was closed before the end (broken pipe)\n"


def test_a_folder_name_that_is_not_utf8(tmp_path):
    # Such names (bytes from another encoding) were tracebacks in replay, report, view and
    # static: pyarrow and rerun take UTF-8 paths only. Now pyarrow gets open files, the tables
    # name the run with U+FFFD for the odd byte, and view refuses the .rrd path in one line.
    import os

    import pandas as pd

    def _arches(*args):  # the output names the folder, with its byte that is not UTF-8
        # A strict locale's stdout, as under en_US.UTF-8 (C.UTF-8's escapes such bytes by itself).
        env = {**os.environ, "PYTHONIOENCODING": "utf-8:strict"}
        return subprocess.run([sys.executable, "-m", "pipeline.cli", *args], capture_output=True, text=True,
                              errors="replace", timeout=300, env=env)

    folder = tmp_path / os.fsdecode(b"bed\xffs")
    shutil.copytree(DATA / "small-64", folder)
    assert _arches("replay", str(folder)).returncode == 0
    with open(folder / "tables" / "taps.parquet", "rb") as f:  # as pandas must read it: pyarrow takes UTF-8 paths only
        assert set(pd.read_parquet(f)["run"]) == {"bed\ufffds"}
    assert _arches("report", str(folder)).returncode == 0 and (folder / "report.md").exists()
    view = _arches("view", str(folder))
    assert view.returncode == 2 and view.stderr.count("\n") == 1 and "is not valid UTF-8" in view.stderr, view.stderr
    assert _arches("view", str(folder), "--out", str(tmp_path / "fine.rrd")).returncode == 0
    # Unfinished, the report names the folder in its first lines, in report.md too.
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["status"], manifest["beds"][0]["status"] = "running", "pending"
    (folder / "manifest.json").write_text(json.dumps(manifest))
    out = _arches("report", str(folder), "--force")
    assert out.returncode == 0 and "is not finished" in out.stderr, out.stderr


def test_a_log_without_its_suffix_is_refused_before_the_replay(tmp_path):
    # Its tables' folder would be the log itself: it replayed in full and then failed ("Not a directory").
    log = tmp_path / "bed"
    shutil.copy(DATA / "small-64" / "bed-000.mcap", log)
    out = _arches("replay", str(log))
    assert out.returncode == 2 and out.stdout == "" and "rename the log to end in .mcap" in out.stderr, out.stderr
    assert _arches("replay", str(log), "--no-tables").returncode == 0
