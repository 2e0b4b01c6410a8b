"""Recordings damaged after the fact: garbage manifests, corrupted logs, missing or cut logs of
finished beds, and foreign files where a resume would write. Each is refused in one line and
leaves the user's files as they were."""
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline import recording
from pipeline.experiment import experiment_of_manifest
from pipeline.log_reader import LogError
from pipeline.replay import replay_log

TINY = ("[scene]\nn_particles = 16\nbox_width = 5.0\nfill_height = 20.0\n[protocol]\nkind = \"taps\"\n"
        "constant_gammas = [1.0]\nconstant_taps = {taps}\nbeds = 2\n")


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "pipeline.cli", *args], capture_output=True, text=True, timeout=600)


def _refused(out, *phrases):
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    for phrase in phrases:
        assert phrase in out.stderr, out.stderr


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """Two finished tiny recordings, of 2 and of 3 taps per bed: {taps: folder}."""
    root = tmp_path_factory.mktemp("recorded")
    folders = {}
    for taps in (2, 3):
        config = root / f"tiny{taps}.toml"
        config.write_text(TINY.format(taps=taps))
        folders[taps] = root / f"rec{taps}"
        made = _cli("record", "--config", str(config), "--out", str(folders[taps]), "--workers", "1", "--quiet")
        assert made.returncode == 0, made.stderr
    return folders


@pytest.fixture
def rec(recorded, tmp_path):
    """A copy of the 2-tap recording to damage."""
    return Path(shutil.copytree(recorded[2], tmp_path / "rec"))


def _edit_manifest(folder: Path, edit) -> None:
    path = folder / "manifest.json"
    manifest = json.loads(path.read_text())
    edit(manifest)
    path.write_text(json.dumps(manifest))


def _unfinished(manifest):
    """As a killed run leaves it: bed 0 not yet complete."""
    manifest["status"] = "running"
    manifest["beds"][0]["status"] = "pending"


GARBAGE = [("x", "beds must be a list"), ([1], "beds[0] must be a JSON object"), ([{"bed": 0}], "beds[0] has no 'log'"),
           ([{"log": 5}], "beds[0] has no 'bed'"), (None, "beds must be a list"),
           ([{"bed": 0, "log": "../bed-000.mcap", "status": "complete", "taps": 3}], "beds[0].log must be a file name"),
           # A bed listed twice was replayed twice (every row doubled); bed numbers out of order.
           ([{"bed": 0, "log": "bed-000.mcap", "status": "complete", "taps": 3}] * 2, "beds[1] is bed 0"),
           ([{"bed": 0, "log": "bed-000.mcap", "status": "complete", "taps": 3},
             {"bed": 1, "log": "bed-000.mcap", "status": "complete", "taps": 3}], "names the log bed-000.mcap of an earlier"),
           ([{"bed": 1, "log": "bed-001.mcap", "status": "complete", "taps": 3}], "beds[0] is bed 1")]


@pytest.mark.parametrize("beds, message", GARBAGE)
def test_a_garbage_manifest_is_refused_by_every_reader(rec, beds, message):
    _edit_manifest(rec, lambda m: m.update(beds=beds))
    for read in (recording.logs, experiment_of_manifest):
        with pytest.raises(recording.RecordingError, match=re.escape(message)) as info:
            read(rec)
        assert str(rec / "manifest.json") in str(info.value) and "\n" not in str(info.value)


def test_a_manifest_of_another_version_is_refused(rec):
    _edit_manifest(rec, lambda m: m.update(version=99))
    _refused(_cli("replay", str(rec)), "manifest.json is version 99 of the manifest; this arches reads version 1")


def test_a_garbage_manifest_is_one_line_on_the_command_line(rec):
    commands = (["replay", str(rec)], ["view", str(rec)], ["record", "--resume", "--out", str(rec), "--workers", "1"])
    for k, (beds, message) in enumerate(GARBAGE):  # every case, the commands in turn
        command = commands[k % len(commands)]
        _edit_manifest(rec, lambda m, beds=beds: m.update(beds=beds))
        _refused(_cli(*command), "manifest.json", message)


def test_a_corrupted_log_is_damaged_not_cut_short(rec, tmp_path):
    log = rec / "bed-000.mcap"
    data = log.read_bytes()
    for offset in (3000, 6000, 10000, 15000, 20000):
        damaged = bytearray(data)
        damaged[offset:offset + 8] = b"\xff" * 8
        path = tmp_path / f"damaged-{offset}.mcap"
        path.write_bytes(damaged)
        with pytest.raises(LogError, match="damaged in bytes") as info:
            replay_log(path)
        where = re.search(r"bytes ([\d,]+) to ([\d,]+)", str(info.value))
        first, last = (int(n.replace(",", "")) for n in where.groups())
        assert first <= offset < last < len(data) and "\n" not in str(info.value)
    out = _cli("replay", str(path))
    _refused(out, "damaged in bytes", "not merely cut short")
    assert not path.with_suffix("").exists()  # no tables of a damaged log
    # A log that is merely cut short (a killed run's) still replays its complete taps.
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:len(data) * 2 // 3])
    result = replay_log(cut)
    assert result.truncated and 1 <= len(result.taps) < 3 and result.ok


def test_a_damaged_length_inside_a_chunk_is_damage_not_out_of_memory(rec):
    # A chunk's records length (after opcode, length, two times, uncompressed size and CRC, and
    # the compression name) made 2^40 times larger: mcap allocates what it says, which raised
    # MemoryError and read as "out of memory" on the command line.
    log = rec / "bed-000.mcap"
    data = bytearray(log.read_bytes())
    start = data.index(b"\x06", 8)  # the first chunk record (opcode 6) after the header
    assert data[start + 1 + 8 + 16 + 8 + 4:start + 1 + 8 + 16 + 8 + 4 + 8] == b"\x04\0\0\0zstd"
    data[start + 1 + 8 + 16 + 8 + 4 + 8 + 5] ^= 0x0F
    log.write_bytes(data)
    out = _cli("replay", str(rec))
    _refused(out, "damaged in bytes", "a length in it is too large to read")


@pytest.mark.parametrize("damage", ["deleted", "cut", "a folder"])
def test_a_finished_bed_without_its_whole_log_is_refused(rec, damage):
    log = rec / "bed-001.mcap"
    whole = log.read_bytes()
    if damage == "cut":
        log.write_bytes(whole[:len(whole) // 2])
    else:
        log.unlink()
    if damage == "a folder":
        log.mkdir()
    problem = {"deleted": "is missing", "cut": "is cut short or damaged", "a folder": "is not a file"}[damage]
    _refused(_cli("replay", str(rec)), "calls bed 1 complete", f"bed-001.mcap {problem}")
    assert not (rec / "tables").exists()
    if damage == "a folder":  # (it said "is missing")
        return
    before = {p.name: p.read_bytes() for p in rec.iterdir()}
    _refused(_cli("record", "--resume", "--out", str(rec), "--workers", "1", "--quiet"), "calls bed 1 complete")
    assert {p.name: p.read_bytes() for p in rec.iterdir()} == before
    # What the message offers works: marked pending, the bed is recorded again as it was.
    _edit_manifest(rec, lambda m: m["beds"][1].update(status="pending"))
    assert _cli("record", "--resume", "--out", str(rec), "--workers", "1", "--quiet").returncode == 0
    assert log.read_bytes() == whole


def test_a_finished_log_with_fewer_taps_than_the_manifest_says_is_refused(rec):
    _edit_manifest(rec, lambda m: m["beds"][1].update(taps=4))
    _refused(_cli("replay", str(rec)), "calls bed 1 complete", "holds 3 complete taps of 4")


def _foreign_mcap(path: Path) -> None:
    from mcap.writer import Writer

    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        channel = writer.register_channel("/camera", "json", writer.register_schema("x", "jsonschema", b"{}"))
        writer.add_message(channel, 0, b"{}", 0)
        writer.finish()


def _damage_at_6000(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[6000:6008] = b"\xff" * 8
    path.write_bytes(data)


@pytest.mark.parametrize("intruder, message", [
    ("foreign", "not an arches log"),
    ("other protocol", "its /run message is not bed 0 of this recording (its protocol differs"),
    ("other bed", "its /run message is not bed 0 of this recording"),
    ("damaged", "damaged in bytes"),
])
def test_resume_refuses_a_file_that_is_not_this_beds_log(recorded, rec, intruder, message):
    log = rec / "bed-000.mcap"
    if intruder == "foreign":
        _foreign_mcap(log)
    elif intruder == "other protocol":
        shutil.copy(recorded[3] / "bed-000.mcap", log)
    elif intruder == "other bed":
        shutil.copy(rec / "bed-001.mcap", log)
    else:
        _damage_at_6000(log)
    _edit_manifest(rec, _unfinished)
    mine = log.read_bytes()
    _refused(_cli("record", "--resume", "--out", str(rec), "--workers", "1", "--quiet"), message,
             "move it away before resuming")
    assert log.read_bytes() == mine


def test_resume_still_continues_a_cut_log_and_restarts_an_empty_one(rec):
    log = rec / "bed-000.mcap"
    whole = log.read_bytes()
    _edit_manifest(rec, _unfinished)
    for cut in (len(whole) * 2 // 3, 5):  # after some complete taps; inside the magic
        log.write_bytes(whole[:cut])
        assert _cli("record", "--resume", "--out", str(rec), "--workers", "1", "--quiet").returncode == 0
        assert log.read_bytes() == whole
        _edit_manifest(rec, _unfinished)


def test_resuming_a_complete_recording_says_there_is_nothing_to_do(rec):
    before = {p.name: p.read_bytes() for p in rec.iterdir() if p.is_file()}
    out = _cli("record", "--resume", "--out", str(rec), "--workers", "1")
    assert out.returncode == 0 and out.stdout.strip() == f"arches record: {rec} is complete: nothing to resume"
    assert {p.name: p.read_bytes() for p in rec.iterdir() if p.is_file()} == before


def test_a_garbage_footer_is_one_line_and_a_crash_cut_is_cut_short(rec, tmp_path):
    log = rec / "bed-000.mcap"
    whole = log.read_bytes()
    # The footer's summary_start (bytes 9-17 of the 29-byte footer before the closing magic):
    # mcap's summary reader then seeks anywhere (OSError or ValueError, formerly a traceback).
    broken = bytearray(whole)
    broken[len(whole) - 8 - 29 + 16] ^= 0x7F
    log.write_bytes(bytes(broken))
    _refused(_cli("replay", str(rec)), "calls bed 0 complete", "bed-000.mcap is cut short or damaged")
    # A crash, unlike a kill, can leave zeros after the last byte that reached the disk.
    crashed = tmp_path / "crashed.mcap"
    crashed.write_bytes(whole[:len(whole) * 2 // 3] + bytes(5000))
    result = replay_log(crashed)
    assert result.truncated and 0 < len(result.taps) < 3


def _rewritten(source: Path, path: Path, topic: str, edit) -> None:
    """The log source copied message by message, with edit applied to the first JSON message of topic:
    a log whose every CRC holds and whose content is wrong."""
    from pipeline import log_schema as S
    from pipeline.log_reader import LogReader
    from pipeline.log_writer import LogWriter

    writer, done = LogWriter(path, None), False
    for t, ns, data in LogReader(source).raw_messages():
        if t == topic and not done:
            value = json.loads(data)
            edit(value)
            data, done = S.encode_json(value), True
        writer.copy(t, ns, data)
    writer.close()


@pytest.mark.parametrize("topic, edit, message", [
    # Each was a traceback in replay or view (a format code meeting a string, a frame indexed
    # past its end).
    ("/taps", lambda v: v.update(gamma="x"), "a /taps message does not follow its schema: gamma must be of type number"),
    ("/taps", lambda v: v.pop("tap"), "a /taps message does not follow its schema: the message has no 'tap'"),
    ("/run", lambda v: v["scene"].update(n_particles=17), "a frame of tap 0 holds 16 values per array for the "
                                                          "scene's 17 disks"),
])
def test_a_log_whose_content_breaks_the_format_is_one_line(tmp_path, recorded, topic, edit, message):
    path = tmp_path / "edited.mcap"
    _rewritten(recorded[2] / "bed-000.mcap", path, topic, edit)
    with pytest.raises(LogError, match=re.escape(message)):
        replay_log(path)
    for command in (["replay", "--no-tables", str(path)], ["view", str(path), "--out", str(tmp_path / "v.rrd")]):
        _refused(_cli(*command), message)
