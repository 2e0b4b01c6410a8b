"""Experiment protocols end to end: branches, kill and resume, executors, bad configs."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import sim
from conftest import alive, child_processes
from pipeline import experiment as E
from pipeline.protocols import Experiment, Protocol, annealing_schedule, load_preset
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


def test_presets_load_and_schedules_match_the_paper():
    paper = load_preset("paper").protocol
    schedule = annealing_schedule(paper)
    assert len(schedule) == 1 + 478 + 477  # one cycle, about 960 taps
    assert schedule[478].gamma == pytest.approx(6.4052) and schedule[-1].gamma == pytest.approx(0.0134)
    assert paper.constant_gammas == (0.71, 4.99) and paper.constant_taps == 1000
    for name in ("quick", "figures"):
        assert load_preset(name).protocol.kind == "annealing"


@pytest.mark.parametrize("protocol,message", [
    ("constant_gammas = [-1.0]", "each must lie in"),
    ("delta_gamma = 9.0", "is larger than protocol.gamma_max"),
    ("constant_taps = 0", "constant_taps must be at least 1"),
    ("beds = 0", "beds must be at least 1"),
    ("kind = \"shake\"", "protocol.kind must be one of"),
    ("gamma_max = -2.0", "gamma_max must be positive"),
    ("tapz = 3", "unknown key 'tapz'"),
])
def test_bad_protocol_is_one_clear_line(tmp_path, protocol, message):
    path = tmp_path / "bad.toml"
    path.write_text(f"[protocol]\n{protocol}\n")
    out = _cli("record", "--config", str(path), "--out", str(tmp_path / "rec"))
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and message in out.stderr, out.stderr
    assert not (tmp_path / "rec").exists()


def test_unknown_preset_and_bad_flags(tmp_path):
    rec = str(tmp_path / "r")
    for args, message in [(("--preset", "slow", "--out", rec), "unknown preset 'slow'"),
                          (("--taps", "0", "--out", rec), "--taps must be at least 1"),
                          (("--taps", "2", "--gamma", "-1", "--out", rec), "--gamma must be positive"),
                          (("--workers", "0", "--out", rec), "--workers must be at least 1"),
                          (("--resume",), "--resume needs --out"),
                          (("--resume", "--out", rec), "is not a recording")]:
        out = _cli("record", *args)
        assert out.returncode == 2 and out.stderr.count("\n") == 1 and message in out.stderr, (args, out.stderr)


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


def test_killed_runs_resume_to_the_uninterrupted_result(tmp_path):
    config = tmp_path / "exp.toml"
    config.write_text(CONFIG.format(beds=1, cycles=1))
    t0 = time.perf_counter()
    ref = _cli("record", "--config", str(config), "--out", str(tmp_path / "ref"), "--workers", "1", "--quiet")
    duration = time.perf_counter() - t0
    assert ref.returncode == 0, ref.stderr
    expected = _replayed(tmp_path / "ref")
    out = tmp_path / "killed"
    rng = np.random.default_rng(5)
    args = ["--out", str(out), "--workers", "1", "--quiet"]
    first = True
    kills = 0
    for _ in range(6):
        cmd = [sys.executable, "-m", "pipeline.cli", "record"] + (["--config", str(config)] if first else ["--resume"]) + args
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        first = False
        # Each resumed run has less left to do; kill early enough that most runs are cut.
        time.sleep(rng.uniform(0.2, 0.5) * duration)
        if proc.poll() is not None:
            break
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=600)
        kills += 1
    done = _cli("record", "--resume", *args)
    assert done.returncode == 0, done.stderr
    assert kills >= 2
    assert _replayed(out) == expected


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
    # A worker looks for its coordinator every 50,000 steps, a fraction of a second for 48
    # disks: after 5 s no log may grow any more (without the check they grew for minutes).
    time.sleep(5)
    sizes = {log: log.stat().st_size for log in out.glob("bed-*.mcap")}
    time.sleep(5)
    assert {log: log.stat().st_size for log in out.glob("bed-*.mcap")} == sizes
    # Idle workers too (the ramp's worker has nothing left to do): they poll once a second.
    # Without the watcher an idle worker lived on for good (found after every make test).
    deadline = time.monotonic() + 20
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
    # (10^4 steps of 1e-4); 3333 steps of 3e-4 round it to within 0.01%.
    assert replace(fast.protocol, settle_steps=paper.protocol.settle_steps) == paper.protocol
    assert fast.scene == paper.scene.replace(dt=fast.scene.dt) and fast.scene.dt > paper.scene.dt
    assert fast.protocol.settle_steps * fast.scene.dt == pytest.approx(
        paper.protocol.settle_steps * paper.scene.dt, rel=1e-3)
