"""Experiment protocols end to end: branches, kill and resume, executors, bad configs."""
import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

import sim
from conftest import alive, child_processes
from pipeline import experiment as E
from pipeline import log_schema as S
from pipeline.log_reader import LogError, LogReader
from pipeline.protocols import (Experiment, Protocol, annealing_schedule, experiment_from_dict, load_experiment,
                                load_preset)
from pipeline.replay import replay_log

SCENE = sim.Scene(n_particles=48, box_width=7.0, fill_height=15.0, seed=3)
CONFIG = """
[scene]
n_particles = 48
box_width = 7.0
fill_height = 15.0
seed = 3
[protocol]
kind = "annealing"
beds = {beds}
delta_gamma = 1.0
gamma_max = 2.0
cycles = {cycles}
constant_gammas = [1.0]
constant_taps = 2
"""


def _cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "pipeline.cli", *args], capture_output=True, text=True,
                          timeout=900, **kw)


def _replayed(folder: Path):
    """Every bed's saved configurations as (bed, tap, phase, branch, cycle, digest, frame bytes)."""
    out = []
    for log in sorted(folder.glob("bed-*.mcap")):
        result = replay_log(log, keep_frames=True)
        assert result.ok and not result.truncated
        for t in result.taps:
            frame = np.concatenate([t.frame[k] for k in ("x", "y", "vx", "vy", "omega")]).tobytes()
            out.append((log.name, t.tap, t.phase, t.branch, t.cycle, t.state.digest(), frame))
    return out


def test_annealing_branches_and_digests(tmp_path):
    experiment = Experiment(SCENE, Protocol(beds=1, delta_gamma=1.0, gamma_max=2.0, cycles=2,
                                            constant_gammas=(1.0,), constant_taps=2), "small")
    outcomes = E.run_experiment(experiment, tmp_path, workers=1, report=lambda line: None)
    assert [o.status for o in outcomes] == ["complete", "complete"]
    ramp = replay_log(tmp_path / "bed-000.mcap")
    assert ramp.ok
    got = [(t.phase, t.cycle, t.branch, t.gamma) for t in ramp.taps]
    assert got == [("deposit", 0, "deposit", 0.0),
                   ("up", 1, "irreversible", 1.0), ("up", 1, "irreversible", 2.0), ("down", 1, "reversible", 1.0),
                   ("up", 2, "reversible", 1.0), ("up", 2, "reversible", 2.0), ("down", 2, "reversible", 1.0)]
    run = replay_log(tmp_path / "bed-001.mcap")
    assert run.ok and [t.branch for t in run.taps] == ["constant"] * 3
    # The constant run starts from the bed's configuration at Gamma 1 on the first way down.
    assert run.taps[0].state.digest() == ramp.taps[3].state.digest()
    # ... which the runs table names, with the settings that change the physics.
    from pipeline.tables import recording_tables

    runs = recording_tables(tmp_path, static=False)["runs"].to_pandas().set_index("bed")
    assert list(runs["start_log"]) == ["", "bed-000.mcap"] and list(runs["start_tap"]) == [-1, 3]
    assert list(runs["omega"]) == [2.0, 2.0] and list(runs["dashpot_velocity"]) == ["predicted"] * 2
    # Every /run and /taps message follows the JSON schema its channel names, and the schema
    # declares every field written (an outside reader learns the fields from it).
    from pipeline import log_schema as S
    from pipeline.log_reader import LogReader

    seen = set()
    for log in ("bed-000.mcap", "bed-001.mcap"):
        for topic, _, value in LogReader(tmp_path / log).messages():
            if topic in S.JSON_SCHEMAS:
                assert S.schema_problem(value, S.JSON_SCHEMAS[topic][1], strict=True) is None, (log, topic)
                seen.add(topic)
    assert seen == set(S.JSON_SCHEMAS)


def test_presets_load_and_schedules_match_the_paper():
    paper = load_preset("paper").protocol
    schedule = annealing_schedule(paper)
    assert len(schedule) == 1 + 478 + 477  # one cycle, about 960 taps
    assert schedule[478].gamma == pytest.approx(6.4052) and schedule[-1].gamma == pytest.approx(0.0134)
    assert paper.constant_gammas == (0.71, 4.99) and paper.constant_taps == 1000
    # The constant runs tap at the Gamma of the ramp's configuration they start from: the
    # paper's 0.71 and 4.99 are its ramp's 53 and 372 x 0.0134, rounded.
    from pipeline.beds import bed_tasks

    runs = [t for t in bed_tasks(load_preset("paper"), Path("rec")) if t.kind == "constant"]
    assert [{s.gamma for s in t.schedule} for t in runs] == [{53 * 0.0134}, {372 * 0.0134}]
    assert [schedule[t.parent_tap].gamma for t in runs] == [53 * 0.0134, 372 * 0.0134]
    for name in ("quick", "figures"):
        assert load_preset(name).protocol.kind == "annealing"


@pytest.mark.parametrize("protocol,message", [
    ("constant_gammas = [-1.0]", "each Gamma must be a positive finite number"),
    ("constant_gammas = [7.0]", "each must lie in (0, gamma_max"),
    ("delta_gamma = 9.0", "is larger than protocol.gamma_max"),
    ("constant_taps = 0", "constant_taps must be at least 1"),
    ("beds = 0", "beds must be at least 1"),
    ("kind = \"shake\"", "protocol.kind must be one of"),
    ("gamma_max = -2.0", "gamma_max must be positive"),
    ("tapz = 3", "unknown key 'tapz'"),
    ("constant_gammas = [nan]", "each Gamma must be a positive finite number"),
    ("constant_gammas = [inf]", "each Gamma must be a positive finite number"),
    ("kind = \"taps\"\nconstant_gammas = [1.0]\nconstant_taps = 100000000000", "more than 1,000,000 taps"),
    ("cycles = 1" + "0" * 400, "protocol.cycles is too large"),
    ("max_tap_steps = 10000000000000000000000000000000", "is too large"),
    ("delta_gamma = 1e-300", "more than 1,000,000 taps"),
    ("beds = 100000000000", "is more than 10,000"),
])
def test_bad_protocol_is_one_clear_line(tmp_path, protocol, message):
    path = tmp_path / "bad.toml"
    path.write_text(f"[protocol]\n{protocol}\n")
    out = _cli("record", "--config", str(path), "--out", str(tmp_path / "rec"))
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and message in out.stderr, out.stderr
    assert not (tmp_path / "rec").exists()


@pytest.mark.parametrize("text,message", [
    # Values whose tap amplitude Gamma / omega^2 overflows or vanishes (omega**2 itself overflows
    # from 1.34e154): they used to pass validation and fail in the first tap with a traceback.
    ("[protocol]\nkind = \"taps\"\nconstant_gammas = [1.0]\nomega = 1e300", "makes a tap of Gamma 1 move the box by 0 d"),
    ("[protocol]\nkind = \"taps\"\nconstant_gammas = [1.0]\nomega = 1.4e154", "move the box by 0 d"),
    ("[protocol]\nomega = 1e-200", "makes a tap of Gamma 0.0134 move the box by inf d"),
    ("[protocol]\nomega = 0", "protocol.omega must be positive, got 0.0"),
    ("[protocol]\nsettle_steps = -5", "protocol.settle_steps must be positive, got -5"),
    ("[protocol]\nconstant_gammas = [[1.0]]", "constant_gammas must be a list of numbers, got [[1.0]]"),
    ('[protocol]\nconstant_gammas = "1.0"', "constant_gammas must be a list of numbers, got '1.0'"),
    # The name is the default folder recordings/NAME: "" made it recordings/ itself, which a
    # later --force emptied, other recordings included.
    ('name = ""', "x.toml must be a plain folder name, got ''"),
    ('name = "../../etc/x"', "must be a plain folder name, got '../../etc/x'"),
    ('name = "/tmp/elsewhere"', "must be a plain folder name"),
    ('name = ".."', "must be a plain folder name, got '..'"),
    # Gamma 1e300 passed and failed in the first tap with an overlap; 2000 is the bound at the
    # paper's dt and omega (0.1 d * 2 / 1e-4), 2100 just beyond it, the ramp's gamma_max too.
    ("[protocol]\nkind = \"taps\"\nconstant_gammas = [1e300]", "a tap of Gamma 1e+300 moves the base 5e+295 d"),
    ("[protocol]\nkind = \"taps\"\nconstant_gammas = [2100.0]", "moves the base 0.105 d in one step"),
    ("[protocol]\ngamma_max = 2100.0\ndelta_gamma = 100.0\nconstant_gammas = []", "(Gamma below 2e+03"),
    # Without weight a deposit never settles: each bed ran max_tap_steps and said "NOT settled".
    ("[scene]\ngravity = 0.0", "scene.gravity = 0: an experiment needs weight"),
    # Supports are read along the box's vertical: under tilted gravity they meant nothing.
    ("[scene]\ntilt_degrees = 30.0", "scene.tilt_degrees = 30: an experiment's supports"),
])
def test_experiments_the_run_could_not_carry_out_are_refused_up_front(tmp_path, text, message):
    path = tmp_path / "x.toml"
    path.write_text(text)
    with pytest.raises(sim.ConfigError) as info:
        load_experiment(path)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_a_recording_made_before_names_were_checked_keeps_its_name():
    # Its folder is --out, so the name is only a label: a resume must not refuse it.
    assert experiment_from_dict(tomllib.loads('name = "runs/tiny"'), "manifest.json", "x").name == "runs/tiny"


def test_unknown_preset_and_bad_flags(tmp_path):
    rec = str(tmp_path / "r")
    for args, message in [(("--preset", "slow", "--out", rec), "unknown preset 'slow'"),
                          (("--taps", "0", "--out", rec), "--taps must be at least 1"),
                          (("--taps", "2", "--gamma", "-1", "--out", rec), "--gamma must be positive"),
                          (("--taps", "2", "--gamma", "inf", "--out", rec), "--gamma must be positive and finite, got inf"),
                          (("--workers", "0", "--out", rec), "--workers must be at least 1"),
                          (("--resume",), "--resume needs --out"),
                          (("--resume", "--out", rec), "is not a recording"),
                          # Flags that would otherwise be ignored without a word.
                          (("--gamma", "2", "--out", rec), "--gamma is the Gamma of --taps: give --taps too"),
                          (("--scheduler", "tcp://host:1", "--out", rec), "give --executor dask too"),
                          (("--resume", "--out", rec, "--seed", "3", "--frames-every", "10"),
                           "drop --seed, --frames-every"),
                          (("--resume", "--out", rec, "--force"), "--resume keeps the recording and --force replaces it"),
                          # Checked before the folder is made: a corrected command must not find it taken.
                          (("--executor", "dask", "--out", rec), "--executor dask needs --scheduler")]:
        out = _cli("record", *args)
        assert out.returncode == 2 and out.stderr.count("\n") == 1 and message in out.stderr, (args, out.stderr)
        assert not Path(rec).exists(), args


def test_an_unreachable_dask_scheduler_changes_nothing(tmp_path):
    # It was reached only once the folder was made: a retry then found it taken, and with
    # --force the recording it was to replace was already gone.
    rec, config = tmp_path / "rec", tmp_path / "tiny.toml"
    config.write_text("[scene]\nn_particles = 16\nbox_width = 5.0\nfill_height = 20.0\n")
    assert _cli("record", "--taps", "1", "--config", str(config), "--out", str(rec), "--quiet").returncode == 0
    before = {p.name: p.read_bytes() for p in rec.iterdir() if p.is_file()}
    env = {**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "1s"}  # not dask's 30 s
    for target in (rec, tmp_path / "new"):
        out = _cli("record", "--taps", "1", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:1",
                   "--out", str(target), "--force", env=env)
        assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
        assert "cannot reach the Dask scheduler at tcp://127.0.0.1:1" in out.stderr, out.stderr
    # An address dask cannot parse was a ValueError traceback.
    for address in ("garbage", "tcp://localhost:abc"):
        out = _cli("record", "--taps", "1", "--executor", "dask", "--scheduler", address, "--out", str(rec), "--force")
        assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
        assert f"--scheduler {address!r} is not an address dask takes" in out.stderr, out.stderr
    assert {p.name: p.read_bytes() for p in rec.iterdir() if p.is_file()} == before
    assert not (tmp_path / "new").exists()
    # --force through a symbolic link: rmtree refuses a link, with a traceback; now one line.
    link = tmp_path / "link"
    link.symlink_to(rec)
    out = _cli("record", "--taps", "1", "--config", str(config), "--out", str(link), "--force", "--quiet")
    assert out.returncode == 2 and "is a symbolic link: give the folder it points to" in out.stderr, out.stderr
    assert {p.name: p.read_bytes() for p in rec.iterdir() if p.is_file()} == before
    # More workers than beds: one process per bed (a trillion was an OverflowError in the pool).
    out = _cli("record", "--taps", "1", "--config", str(config), "--out", str(tmp_path / "many"),
               "--workers", "1000000000000")
    assert out.returncode == 0 and "1 worker(s)" in out.stdout, out.stderr


def test_taps_flag_keeps_how_the_config_runs_each_tap(tmp_path):
    # --taps replaces which taps the protocol makes, not its beds or settle criterion (once,
    # only frames_every was kept: the config's beds and settle_steps were silently dropped).
    config = tmp_path / "c.toml"
    config.write_text("[scene]\nn_particles = 16\nbox_width = 5.0\nfill_height = 20.0\n[protocol]\n"
                      "kind = \"annealing\"\nbeds = 2\nsettle_steps = 3000\nomega = 3.0\nconstant_gammas = []\n")
    out = _cli("record", "--config", str(config), "--taps", "1", "--gamma", "0.5", "--out", str(tmp_path / "r"), "--quiet")
    assert out.returncode == 0, out.stderr
    manifest = json.loads((tmp_path / "r" / "manifest.json").read_text())
    protocol = manifest["protocol"]
    assert (protocol["kind"], protocol["constant_gammas"], protocol["constant_taps"]) == ("taps", [0.5], 1)
    assert (protocol["beds"], protocol["settle_steps"], protocol["omega"]) == (2, 3000, 3.0)
    assert len(manifest["beds"]) == 2


def test_seeds_of_every_bed_must_fit_int64():
    with pytest.raises(sim.ConfigError, match="do not fit in 0 .. 2"):
        Experiment(SCENE.replace(seed=2**63 - 1), Protocol(beds=2))


TINY = "[scene]\nn_particles = 16\nbox_width = 5.0\nfill_height = 20.0\n[protocol]\nkind = \"taps\"\n" \
       "constant_gammas = [1.0]\nconstant_taps = {taps}\n"


def test_force_replaces_recordings_only(tmp_path):
    config = tmp_path / "tiny.toml"
    config.write_text(TINY.format(taps=1))
    mine = tmp_path / "mydata"
    (mine / "sub").mkdir(parents=True)
    (mine / "thesis.tex").write_text("years of work")
    for flags in ((), ("--force",)):
        out = _cli("record", "--config", str(config), "--out", str(mine), "--workers", "1", "--quiet", *flags)
        assert out.returncode == 2 and out.stderr.count("\n") == 1 and "not an arches recording" in out.stderr
    assert (mine / "thesis.tex").read_text() == "years of work" and (mine / "sub").is_dir()
    rec = tmp_path / "rec"
    first = _cli("record", "--config", str(config), "--out", str(rec), "--workers", "1", "--quiet")
    # --quiet drops the progress lines only: what runs and where it went stay.
    lines = first.stdout.splitlines()
    assert first.returncode == 0 and len(lines) == 2 and lines[0].startswith("arches record: "), first.stdout
    assert lines[1] == f"wrote {rec}; replay it with: arches replay {rec}"
    again = _cli("record", "--config", str(config), "--out", str(rec), "--workers", "1", "--quiet")
    # Complete, so there is nothing to resume: the message offers --force only.
    assert again.returncode == 2 and "holds a recording; use --force to replace it" in again.stderr
    assert _cli("record", "--config", str(config), "--out", str(rec), "--workers", "1", "--quiet",
                "--force").returncode == 0
    # What the file system refuses is one line too (status 1), not a traceback.
    blocked = _cli("record", "--config", str(config), "--out", str(mine / "thesis.tex" / "rec"), "--quiet")
    assert blocked.returncode == 1 and blocked.stderr.count("\n") == 1 and "Not a directory" in blocked.stderr
    # A recording that another process is making is neither resumed nor replaced: two resumes at
    # once mixed their manifest writes (one failed on the other's rename).
    from pipeline import recording

    manifest = json.loads((rec / "manifest.json").read_text())
    manifest["beds"][0]["status"] = "pending"  # something to resume (a complete one has nothing, lock or not)
    (rec / "manifest.json").write_text(json.dumps(manifest))
    held = recording.lock(rec)
    before = {p.name: p.read_bytes() for p in rec.iterdir()}
    for flags in (("--resume",), ("--config", str(config), "--force")):
        out = _cli("record", *flags, "--out", str(rec), "--workers", "1")
        assert out.returncode == 2 and out.stdout == "" and out.stderr.count("\n") == 1, out.stderr
        assert "is being recorded by another arches process" in out.stderr
    assert {p.name: p.read_bytes() for p in rec.iterdir()} == before
    held.close()
    # A resume never writes over a bed log that is not an MCAP file.
    manifest = json.loads((rec / "manifest.json").read_text())
    manifest["beds"][0]["status"] = "pending"
    (rec / "manifest.json").write_text(json.dumps(manifest))
    (rec / "bed-000.mcap").write_bytes(b"my own notes, not a log")
    out = _cli("record", "--resume", "--out", str(rec), "--workers", "1")
    assert out.returncode == 2 and "not an MCAP file; move it away before resuming" in out.stderr
    assert out.stdout == ""  # refused before the header that starts a run
    assert (rec / "bed-000.mcap").read_bytes() == b"my own notes, not a log"


@pytest.mark.parametrize("after_manifest", [True, False])
def test_a_full_disk_while_recording_is_one_line_that_says_what_is_left(tmp_path, monkeypatch, capsys, after_manifest):
    # It was four chained tracebacks; with no manifest written yet it offered a --resume that could
    # not work, and left a folder that the next record refused even with --force.
    from pipeline import cli, recording

    real = E.run_experiment

    def full_disk(experiment, folder, **kw):
        if after_manifest:
            recording.write_manifest(folder, {**experiment.to_dict(), "status": "running", "beds": []})
        else:
            (folder / "manifest.json.tmp").write_text("{")  # a write that the full disk cut short
        raise OSError(28, "No space left on device")

    config = tmp_path / "tiny.toml"
    config.write_text(TINY.format(taps=1))
    out = tmp_path / "rec"
    monkeypatch.setattr(E, "run_experiment", full_disk)
    assert cli.main(["record", "--config", str(config), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("arches: error: No space left on device; "), err
    if after_manifest:
        assert f"every completed tap is kept: continue with arches record --resume --out {out}" in err
        return
    assert err.endswith(f"nothing was recorded in {out}\n")
    monkeypatch.setattr(E, "run_experiment", real)
    assert cli.main(["record", "--config", str(config), "--out", str(out), "--quiet"]) == 0  # not refused


@pytest.mark.parametrize("stop, how, status", [("ctrl-c", "interrupted", 130), ("kill", "terminated", 143)])
def test_ctrl_c_keeps_the_taps_and_says_how_to_resume(tmp_path, stop, how, status):
    config = tmp_path / "tiny.toml"
    config.write_text(TINY.format(taps=400))
    out = tmp_path / "rec"
    # Two workers, one busy and one idle. Ctrl-C: SIGINT to the whole process group, as a
    # terminal sends it (before, each worker printed its own KeyboardInterrupt traceback);
    # kill: SIGTERM to the coordinator alone (before, it died without the resume line).
    # SIGINT's default action restored in the child: a suite run as a background job (`make test &`)
    # has it ignored, and Python then never raises KeyboardInterrupt.
    proc = subprocess.Popen([sys.executable, "-m", "pipeline.cli", "record", "--config", str(config), "--out",
                             str(out), "--workers", "2", "--quiet"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 300
    while proc.poll() is None and _complete_taps(out) < 3 and time.monotonic() < deadline:
        time.sleep(0.02)
    workers = child_processes(proc.pid)
    if stop == "ctrl-c":
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.terminate()
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == status and err.count("\n") == 1, err
    assert f"arches: {how}; every completed tap is kept" in err and f"arches record --resume --out {out}" in err
    # Ended with the coordinator. Multiprocessing's resource tracker, also a child, exits only
    # once every other process has closed its pipe: it was seen alive the instant the
    # coordinator had returned, so the children get a moment to finish exiting.
    deadline = time.monotonic() + 10
    while [pid for pid in workers if alive(pid)] and time.monotonic() < deadline:
        time.sleep(0.05)
    assert workers and not [pid for pid in workers if alive(pid)]
    assert _complete_taps(out) >= 3
    # Read as it stands, the stopped recording says it is not finished: once, replay and report
    # said nothing of it, and a log its writer closed cleanly read as a whole bed.
    replayed = _cli("replay", str(out))
    assert replayed.returncode == 0 and replayed.stderr.count("\n") == 1, replayed.stderr
    assert "is not finished: 0 of 1 beds complete" in replayed.stderr and "--resume" in replayed.stderr
    assert "the bed stopped after" in replayed.stdout and "of its 401 saved configurations" in replayed.stdout
    reported = _cli("report", str(out))
    assert reported.returncode == 0 and "is not finished" in reported.stderr, reported.stderr
    assert "**Not finished**" in (out / "report.md").read_text()
    assert _cli("record", "--resume", "--out", str(out), "--workers", "2", "--quiet").returncode == 0


def test_workers_and_dask_give_identical_logs(tmp_path):
    distributed = pytest.importorskip("distributed")
    experiment = Experiment(SCENE, Protocol(beds=2, delta_gamma=1.0, gamma_max=2.0, cycles=1,
                                            constant_gammas=(1.0,), constant_taps=1), "exec")
    runs = {}
    for name, kw in [("one", {"workers": 1}), ("two", {"workers": 2})]:
        E.run_experiment(experiment, tmp_path / name, report=lambda line: None, **kw)
        runs[name] = tmp_path / name
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        E.run_experiment(experiment, tmp_path / "dask", executor="dask", scheduler=cluster.scheduler_address,
                         report=lambda line: None)
    runs["dask"] = tmp_path / "dask"
    logs = sorted(p.name for p in runs["one"].glob("bed-*.mcap"))
    assert logs == ["bed-000.mcap", "bed-001.mcap", "bed-002.mcap", "bed-003.mcap"]
    for log in logs:
        reference = (runs["one"] / log).read_bytes()
        assert (runs["two"] / log).read_bytes() == reference, log
        assert (runs["dask"] / log).read_bytes() == reference, log


def _complete_taps(folder: Path) -> int:
    """Checkpoints (one per complete tap) in the bed logs of folder, as a resume would find them."""
    total = 0
    for log in folder.glob("bed-[0-9][0-9][0-9].mcap"):  # not a resume's bed-NNN.resume.mcap copy
        try:
            total += sum(topic == S.CHECKPOINT for topic, _, _ in LogReader(log).raw_messages())
        except LogError:  # caught before its first chunk reached the file
            pass
    return total


def test_killed_runs_resume_to_the_uninterrupted_result(tmp_path):
    config = tmp_path / "exp.toml"
    config.write_text(CONFIG.format(beds=1, cycles=1).replace("constant_taps = 2", "constant_taps = 30"))
    ref = _cli("record", "--config", str(config), "--out", str(tmp_path / "ref"), "--workers", "1", "--quiet")
    assert ref.returncode == 0, ref.stderr
    expected = _replayed(tmp_path / "ref")
    out = tmp_path / "killed"
    rng = np.random.default_rng(5)
    args = ["--out", str(out), "--workers", "1", "--quiet"]
    first = True
    prefixes = []  # complete taps in the logs at each kill
    for _ in range(6):
        cmd = [sys.executable, "-m", "pipeline.cli", "record"] + (["--config", str(config)] if first else ["--resume"]) + args
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        first = False
        # Kill once the run has got further than the last one (python and numba take longer
        # to start than this whole experiment takes to run: a kill timed from the start would
        # land before the first tap every time and test no resume at all), at a random moment
        # of the taps that follow.
        before = prefixes[-1] if prefixes else 0
        deadline = time.monotonic() + 300
        while proc.poll() is None and _complete_taps(out) <= before and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(rng.uniform(0.0, 0.2))
        if proc.poll() is not None:
            break
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=600)
        prefixes.append(_complete_taps(out))
    done = _cli("record", "--resume", *args)
    assert done.returncode == 0, done.stderr
    assert len(prefixes) >= 2 and prefixes[0] >= 1, prefixes  # resumed from cut logs, more than once
    assert _replayed(out) == expected
    # More than the tables: the resumed logs are the uninterrupted run's, byte for byte (the
    # same messages, checkpoints included, in the same chunks).
    for log in sorted((tmp_path / "ref").glob("bed-*.mcap")):
        assert (out / log.name).read_bytes() == log.read_bytes(), log.name


def test_killing_the_coordinator_stops_its_workers(tmp_path):
    config = tmp_path / "exp.toml"
    config.write_text(CONFIG.format(beds=1, cycles=1).replace("constant_taps = 2", "constant_taps = 500"))
    out = tmp_path / "rec"
    proc = subprocess.Popen([sys.executable, "-m", "pipeline.cli", "record", "--config", str(config),
                             "--out", str(out), "--workers", "2", "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    constant = out / "bed-001.mcap"  # 500 taps: minutes of work once it has started
    deadline = time.monotonic() + 600
    while not (constant.exists() and constant.stat().st_size > 20_000) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert constant.exists(), "the constant-Gamma bed never started"
    workers = child_processes(proc.pid)
    assert workers, "no worker processes found"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)
    # A busy worker looks for its coordinator every 50,000 steps (a fraction of a second for 48
    # disks), an idle one (the ramp's, with nothing left to do) once a second: without the checks
    # the constant bed's log grew for minutes and an idle worker lived on for good (found after
    # every make test). The deadline is slack for a loaded machine, not a speed target.
    deadline = time.monotonic() + 30
    while any(alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not [pid for pid in workers if alive(pid)], "worker processes outlived their coordinator"


def _soften_bed(monkeypatch, index: int) -> None:
    """Make one bed of every experiment blow up: springs so soft that impacts sink 0.2 d deep."""
    from dataclasses import replace

    soft = SCENE.replace(k_n=5.0, max_overlap=0.2)
    real = E.bed_tasks

    def tasks(experiment, folder):
        out = real(experiment, folder)
        out[index] = replace(out[index], scene=soft.replace(seed=out[index].scene.seed))
        return out

    monkeypatch.setattr(E, "bed_tasks", tasks)


def test_a_blow_up_stops_one_bed_and_the_others_finish(tmp_path, monkeypatch):
    _soften_bed(monkeypatch, 1)
    experiment = Experiment(SCENE, Protocol(kind="deposit", beds=3, constant_gammas=()), "blow")
    lines = []
    outcomes = E.run_experiment(experiment, tmp_path, workers=1, report=lines.append)
    assert [o.status == "complete" for o in outcomes] == [True, False, True]
    assert "overlaps" in outcomes[1].status and any("bed 1 stopped" in line for line in lines)
    replay_log(tmp_path / "bed-001.mcap")  # the failed bed's log is still readable
    assert replay_log(tmp_path / "bed-002.mcap").ok


def test_a_constant_run_whose_parent_failed_is_reported_not_raised(tmp_path, monkeypatch):
    _soften_bed(monkeypatch, 0)
    experiment = Experiment(SCENE, Protocol(beds=2, delta_gamma=1.0, gamma_max=1.0, constant_gammas=(1.0,),
                                            constant_taps=1), "orphan")
    outcomes = E.run_experiment(experiment, tmp_path, workers=1, report=lambda line: None)
    status = {o.bed: o.status for o in outcomes}
    assert status[1] == status[3] == "complete"
    assert "overlaps" in status[0] and "cannot start from its parent" in status[2]


def test_the_fast_preset_is_the_paper_protocol_on_a_longer_step():
    from dataclasses import replace

    fast, paper = load_preset("fast"), load_preset("paper")
    # Only dt and the settle criterion differ, and the criterion is the paper's in time
    # (10^4 steps of 1e-4 = 5000 steps of 2e-4).
    assert replace(fast.protocol, settle_steps=paper.protocol.settle_steps) == paper.protocol
    assert fast.scene == paper.scene.replace(dt=fast.scene.dt) and fast.scene.dt > paper.scene.dt
    assert fast.protocol.settle_steps * fast.scene.dt == pytest.approx(
        paper.protocol.settle_steps * paper.scene.dt, rel=1e-12)
