"""Running an experiment: its beds in worker processes or on a Dask cluster, with progress.

Beds: one per seed (seed, seed + 1, ...) with the protocol's deposit and ramps, then for each
of them one constant-Gamma run per Gamma, started as soon as its parent bed has saved the
configuration it starts from. Beds write their own logs and a small progress file; the
coordinator here polls those files, so progress and dependencies work the same for every
executor. Results do not depend on the executor or on the number of workers.
"""
from __future__ import annotations

import importlib.util
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path
from typing import Callable

from pipeline import recording
from pipeline.beds import bed_tasks
from pipeline.deposit import phi_text
from pipeline.projection import eta_seconds
from pipeline.protocols import Experiment, experiment_from_dict
from pipeline.record import BedOutcome, BedTask, resumable_log, run_bed, watch_coordinator

POLL_SECONDS = 0.5
WORKER_EXIT_SECONDS = 10.0  # on Ctrl-C, from SIGTERM to SIGKILL; a worker takes a moment to exit


class ExperimentError(RuntimeError):
    """An experiment that cannot be run as asked (executor, scheduler); one line."""


def manifest_entry(task: BedTask) -> dict:
    entry = {"bed": task.bed, "kind": task.kind, "seed": task.scene.seed, "log": task.log_path.name,
             "taps": len(task.schedule), "status": "pending"}
    if task.parent_log is not None:
        entry.update(gamma=task.schedule[-1].gamma, parent=Path(task.parent_log).name, parent_tap=task.parent_tap)
    return entry


def experiment_of_manifest(folder: Path, manifest: dict | None = None) -> Experiment:
    """The experiment a recording's manifest describes (manifest: recording.read_manifest's, if
    the caller has read it already)."""
    manifest = recording.read_manifest(folder) if manifest is None else manifest
    data = {k: manifest[k] for k in ("name", "scene", "protocol") if k in manifest}
    if "scene" not in data or "protocol" not in data:
        raise recording.RecordingError(f"{folder / recording.MANIFEST} does not describe an experiment")
    return experiment_from_dict(data, str(folder / recording.MANIFEST), data.get("name", folder.name))


class ProgressFile:
    """The lines a bed appends to its progress file (record._write_progress), read as they come:
    new() gives those written since the last call, from where the file ended when this reader was
    made (a resumed run's file still holds the killed run's lines); last is the latest line."""

    def __init__(self, path: Path):
        self.path = path
        self.offset = path.stat().st_size if path.exists() else 0
        self.last: dict = {"taps_done": 0}

    def new(self) -> list[dict]:
        try:
            with open(self.path, "rb") as f:
                f.seek(self.offset)
                data = f.read()
        except OSError:
            return []
        complete = data[:data.rfind(b"\n") + 1]  # a line still being written waits for the next call
        self.offset += len(complete)
        lines = []
        for line in complete.splitlines():
            try:
                lines.append(json.loads(line))
            except ValueError:  # not written by arches: skipped, as a missing file is
                continue
        if lines:
            self.last = lines[-1]
        return lines


def _ready(task: BedTask, by_log: dict[str, BedTask], finished: set[int], progress: dict[int, ProgressFile]) -> bool:
    if task.parent_log is None:
        return True
    parent = by_log[task.parent_log]
    return parent.bed in finished or progress[parent.bed].last.get("taps_done", 0) > task.parent_tap


def processes(workers: int, logs: int) -> int:
    """The worker processes run_experiment starts for this many logs to record: one per log at
    most (a trillion asked for was an OverflowError in the pool)."""
    return min(workers, max(logs, 1))


def check_resumable(tasks: list[BedTask], manifest: dict) -> None:
    """Refuse (LogError) a resume whose unfinished beds have logs that are not theirs, before any
    bed runs: a refusal must not wait for the others to finish."""
    complete = {b["bed"] for b in manifest.get("beds", []) if b.get("status") == "complete"}
    for t in tasks:
        if t.bed not in complete:
            resumable_log(t)


def run_experiment(experiment: Experiment, folder: Path, workers: int = 1, executor: str = "local",
                   scheduler: str | None = None, resume: bool = False,
                   report: Callable[[str], None] = print, manifest_extra: dict | None = None) -> list[BedOutcome]:
    """Record every bed of the experiment under folder (manifest.json, bed-NNN.mcap). The folder is
    used as it is (the CLI's recording.prepare refuses one that holds anything without --force)."""
    folder = Path(folder)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ExperimentError(f"workers must be a positive integer, got {workers!r}")
    check_executor(executor, scheduler)  # before anything is written
    folder.mkdir(parents=True, exist_ok=True)
    tasks = bed_tasks(experiment, folder)
    manifest = {**experiment.to_dict(), **(manifest_extra or {})}
    manifest["status"] = "running"
    old = {}
    if resume:
        previous = recording.read_manifest(folder)
        check_resumable(tasks, previous)
        old = {b["bed"]: b for b in previous.get("beds", [])}
        if "made_by" in previous:  # a resumed demo stays the demo's, which the next demo may replace
            manifest.setdefault("made_by", previous["made_by"])
    manifest["beds"] = [manifest_entry(t) for t in tasks]
    for entry in manifest["beds"]:
        if old.get(entry["bed"], {}).get("status") == "complete":
            entry["status"] = "complete"
    recording.write_manifest(folder, manifest)
    todo = [replace(t, resume=resume) for t in tasks if manifest["beds"][t.bed]["status"] != "complete"]
    finished = {t.bed for t in tasks} - {t.bed for t in todo}
    by_log = {str(t.log_path): t for t in tasks}
    outcomes: dict[int, BedOutcome] = {}
    total = sum(len(t.schedule) for t in tasks)
    progress = {t.bed: ProgressFile(t.progress_path) for t in tasks}
    clock: dict[int, tuple[int, float]] = {}  # bed -> (taps done, its seconds) at its last line
    samples: list[tuple[str, float, float]] = []  # (phase, Gamma, seconds) of the taps seen

    def poll():
        lines = {t.bed: progress[t.bed].new() for t in tasks}
        saved = {t.bed: len(t.schedule) if t.bed in finished else progress[t.bed].last.get("taps_done", 0)
                 for t in tasks}
        for t in tasks:
            for info in lines[t.bed]:
                if "seconds" in info:
                    samples.extend(tap_samples(clock.get(t.bed), info))
                    clock[t.bed] = (info["taps_done"], info["seconds"])
        new = [(t, info) for t in tasks for info in lines[t.bed] if "gamma" in info]  # not a bed's first line
        if not new:
            return
        # One count and one ETA per look: the lines read together share them.
        done, left = sum(saved.values()), eta_seconds(experiment.protocol, samples, list(saved.values()), workers)
        for t, info in new:
            report(f"  bed {t.bed} ({t.kind}, seed {t.scene.seed}): tap {info['taps_done'] - 1}/"
                   f"{len(t.schedule) - 1}, Gamma {info['gamma']:.4g} ({info['phase']}), "
                   f"{'settled' if info['settled'] else 'NOT settled'} in {info['settle_steps']:,} steps, "
                   f"phi {phi_text(info['phi'])} | all beds {done}/{total} configurations, "
                   f"ETA {_eta(left)}")

    def finish(outcome: BedOutcome):
        outcomes[outcome.bed] = outcome
        finished.add(outcome.bed)
        manifest["beds"][outcome.bed]["status"] = outcome.status
        recording.write_manifest(folder, manifest)
        if outcome.status != "complete":
            report(f"  bed {outcome.bed} stopped: {outcome.status}")

    if executor == "local" and workers == 1:
        for task in _order(todo):
            finish(run_bed(task, on_tap=lambda entry: poll()))
    else:
        pool = _pool(executor, processes(workers, len(todo)), scheduler)
        interrupted = False
        try:
            pending, running = list(todo), {}
            while pending or running:
                for task in [t for t in pending if _ready(t, by_log, finished, progress)]:
                    pending.remove(task)
                    running[pool.submit(run_bed, task)] = task
                # Never idle with beds pending: a bed without a parent is ready at once, and one
                # with a parent once the parent has finished (a child of a failed parent then
                # fails on its own, "cannot start from its parent").
                done = [f for f in running if f.done()]  # concurrent.futures and dask futures alike
                if not done:
                    time.sleep(POLL_SECONDS)
                for future in done:
                    running.pop(future)
                    finish(future.result())
                poll()
        except BaseException:  # Ctrl-C, and a failure (a full disk): the other beds stop too
            interrupted = True
            raise
        finally:
            _close(pool, wait=not interrupted)
    for t in tasks:
        t.progress_path.unlink(missing_ok=True)
        t.log_path.with_suffix(".resume.mcap").unlink(missing_ok=True)  # left by a kill mid-copy
    failed = [o for o in outcomes.values() if o.status != "complete"]
    manifest["status"] = "complete" if not failed else "failed"
    recording.write_manifest(folder, manifest)
    return [outcomes[b] for b in sorted(outcomes)]


def _order(tasks: list[BedTask]) -> list[BedTask]:
    """Parents before the runs that start from them (one worker)."""
    return sorted(tasks, key=lambda t: (t.parent_log is not None, t.bed))


def tap_samples(before: tuple[int, float] | None, info: dict) -> list[tuple[str, float, float]]:
    """(phase, Gamma, seconds) of the taps a bed finished since it was last polled at `before`
    (taps done, its seconds). Taps finished between two polls share the time, the last one's
    Gamma standing for all; a bed whose clock went back has restarted (a resume, or a progress
    file left by a killed run), which gives no sample."""
    if before is None or "gamma" not in info:
        return []
    taps, seconds = info["taps_done"] - before[0], info["seconds"] - before[1]
    if taps <= 0 or seconds < 0:
        return []
    return [(info["phase"], info["gamma"], seconds / taps)] * taps


def _eta(projected: float | None) -> str:
    """The projected seconds still to go (pipeline.projection.eta_seconds)."""
    if projected is None:
        return "unknown"
    if projected >= 7200:
        return f"{projected / 3600:.1f} h"
    return f"{projected / 60:.1f} min" if projected >= 60 else f"{projected:.0f} s"


def check_executor(executor: str, scheduler: str | None, reach: bool = False) -> None:
    """What _pool needs of the executor and scheduler that can be known before anything runs;
    with reach, a Dask scheduler is also connected to once (the CLI does so before it makes the
    recording folder, or replaces one with --force, so that an unreachable one changes nothing)."""
    if executor not in ("local", "dask"):
        raise ExperimentError(f"unknown executor {executor!r} (local or dask)")
    if executor == "dask":
        if importlib.util.find_spec("distributed") is None:
            raise ExperimentError("--executor dask needs dask.distributed: .venv/bin/pip install -e '.[dask]' in the checkout")
        if not scheduler:
            raise ExperimentError("--executor dask needs --scheduler ADDRESS (e.g. tcp://host:8786)")
        if reach:
            _dask_client(scheduler).close()


def _dask_client(scheduler: str):
    try:
        from dask.distributed import Client
    except ImportError as exc:  # installed but broken: find_spec cannot tell
        raise ExperimentError(f"--executor dask: dask.distributed does not import ({exc})") from None
    try:
        return Client(scheduler)
    except OSError as exc:  # dask's connection timeout
        raise ExperimentError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    except (ValueError, TypeError) as exc:  # an address dask cannot parse ("host" without a port)
        raise ExperimentError(f"--scheduler {scheduler!r} is not an address dask takes (tcp://host:8786): "
                              f"{exc}") from None


def _pool(executor: str, workers: int, scheduler: str | None):
    """The executor run_experiment checked (check_executor) on entry."""
    if executor == "local":
        # numba's threading layers are not fork-safe: workers start fresh ("spawn").
        return ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                                   initializer=watch_coordinator)
    return _DaskPool(_dask_client(scheduler))


class _DaskPool:
    """The two calls of an executor that the coordinator uses, on a dask.distributed Client."""

    def __init__(self, client):
        self.client = client

    def submit(self, fn, task):
        return self.client.submit(fn, task, pure=False, key=f"arches-bed-{task.bed}-{os.getpid()}-{time.time_ns()}")

    def shutdown(self):
        self.client.close()


def _close(pool, wait: bool = True) -> None:
    """Shut the pool down; without wait (Ctrl-C, a failure) end the local workers now: their logs are cut
    at tap boundaries, like those of a killed run, and a resume continues them."""
    if not wait and isinstance(pool, ProcessPoolExecutor):
        processes = list((getattr(pool, "_processes", None) or {}).values())
        for process in processes:
            process.terminate()
        # Waited for, so that none outlives the command; one deadline for them all.
        deadline = time.monotonic() + WORKER_EXIT_SECONDS
        for process in processes:
            process.join(timeout=max(0.0, deadline - time.monotonic()))
            if process.is_alive():
                process.kill()
                process.join()
        pool.shutdown(wait=False, cancel_futures=True)
        return
    pool.shutdown()
