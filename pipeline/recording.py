"""A recording is one folder: manifest.json and one MCAP log per bed (DESIGN.md Sec. 7)."""
from __future__ import annotations

import json
import os
import shlex
import shutil
from pathlib import Path
from typing import Callable

from pipeline.log_reader import closed_log_taps
from pipeline.log_schema import program_version

MANIFEST = "manifest.json"
FORMAT = "arches-recording"  # what a manifest says first: only such folders are replaced
LOCK = ".arches.lock"  # held by the process that records the folder


class RecordingError(ValueError):
    """A recording folder that cannot be used as asked (one line)."""


def run_name(path: Path) -> str:
    """What the tables and Rerun call a recording folder, a single log or a positions file: its
    name (a file's stem), bytes that are not UTF-8 shown as U+FFFD, since both store UTF-8 text
    (a name with such bytes was a UnicodeEncodeError traceback)."""
    name = path.stem if path.is_file() else path.name
    return os.fsencode(name).decode("utf-8", "replace")


def bed_log_name(bed: int) -> str:
    return f"bed-{bed:03d}.mcap"


def prepare(out: Path, force: bool) -> None:
    """Create the folder; an existing non-empty one is replaced only with force, and only if it
    is a recording: --force must never delete a folder of the user's that merely has that name."""
    if out.exists() and not out.is_dir():
        raise RecordingError(f"{out} exists and is not a folder")
    if out.is_symlink() and force:  # replacing would mean deleting what it points to, or the link alone
        raise RecordingError(f"{out} is a symbolic link: give the folder it points to ({out.resolve()}) with --force")
    # What a run stopped before its first manifest write leaves (a full disk, a kill) is no recording.
    if out.is_dir() and any(p.name not in (LOCK, MANIFEST + ".tmp") for p in out.iterdir()):
        if not (out / MANIFEST).exists():
            raise RecordingError(f"{out} holds files that are not an arches recording; "
                                 "choose another --out (--force replaces recordings only)")
        # Not read_manifest: --force may replace a recording whose manifest or logs are damaged.
        try:
            manifest = manifest_of(out)
        except RecordingError as exc:  # says why it cannot be read
            raise RecordingError(f"{exc}; choose another --out") from None
        if not force:
            resume = ("" if manifest.get("status") == "complete" else
                      f"continue it with arches record --resume --out {shlex.quote(str(out))}, or ")
            raise RecordingError(f"{out} already holds a recording; {resume}use --force to replace it")
        if Path.cwd().resolve().is_relative_to(out.resolve()):
            raise RecordingError(f"{out} holds the current folder; replace it from outside")
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)


def lock(folder: Path):
    """An exclusive lock on the recording in folder, held while the returned file stays open
    (the kernel lets it go when the process ends, however it ends); RecordingError if another
    process holds it: two runs at once mixed their manifest writes."""
    import fcntl

    handle = open(folder / LOCK, "a")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        raise RecordingError(f"{folder} is being recorded by another arches process: wait for it to end, "
                             "or stop it first") from None
    return handle


def _is_recording(folder: Path) -> bool:
    try:
        manifest_of(folder)
    except RecordingError:
        return False
    return True


def claim(out: Path, prepare: Callable[[], None], replacing: bool):
    """prepare() the folder out and return the lock of what it leaves (held while the returned
    file stays open). With replacing (prepare may remove a recording in out), a recording there
    is locked first: one being recorded is refused, not removed. Without it prepare refuses a
    recording by itself, and no lock file is made first (on read-only media that failed before
    the refusal that says what out holds)."""
    before = lock(out) if replacing and _is_recording(out) else None  # lock files in recordings only
    prepare()
    held = lock(out)
    if before is not None:
        before.close()  # the lock of what prepare removed
    return held


def write_manifest(out: Path, manifest: dict) -> None:
    """Write the manifest atomically (a kill never leaves half a manifest)."""
    manifest = {"format": FORMAT, "version": 1, "program_version": program_version(), **manifest}
    tmp = out / (MANIFEST + ".tmp")
    tmp.write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    tmp.replace(out / MANIFEST)


def read_manifest(folder: Path) -> dict:
    """The manifest of the recording in folder, checked: its beds are well formed, and every bed
    it calls complete has its whole log there (else replay would make tables without the bed,
    and a resume, which skips complete beds, would leave it missing).

    Such a bed is refused rather than recorded again: only something outside arches deletes or
    cuts a finished log (a copy cut short, a file removed), so the whole log most likely still
    exists where the folder came from; recording it again would hide that the folder is not what
    the user thinks, and can take hours. The message says how to record it again on purpose.
    """
    path = folder / MANIFEST
    manifest = manifest_of(folder)
    _check_beds(path, manifest.get("beds"))
    for bed in manifest["beds"]:
        if bed["status"] != "complete":
            continue
        log = folder / bed["log"]
        taps = closed_log_taps(log) if log.is_file() else None
        if taps != bed["taps"]:
            problem = ("is not a file" if log.exists() and not log.is_file() else "is missing" if not log.is_file()
                       else "is cut short or damaged" if taps is None else
                       f"holds {taps} complete taps of {bed['taps']}")
            raise RecordingError(f"{path} calls bed {bed['bed']} complete, but its log {log.name} {problem}: "
                                 f"copy the log back, or set the bed's status in {MANIFEST} to \"pending\" and "
                                 "resume to record it again")
    return manifest


def manifest_of(folder: Path) -> dict:
    """The manifest in folder, checked only as an arches manifest (a JSON object of FORMAT): what
    deciding whether a folder may be replaced needs, which a damaged recording must not stop."""
    path = folder / MANIFEST
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise RecordingError(f"{folder} is not a recording (no {MANIFEST})") from None
    except (OSError, ValueError) as exc:
        raise RecordingError(f"{path} cannot be read: {exc}") from None
    if not isinstance(manifest, dict):
        raise RecordingError(f"{path} is not an arches manifest (not a JSON object)")
    if manifest.get("format") != FORMAT:
        raise RecordingError(f"{path} is not an arches manifest (its format is not {FORMAT!r})")
    if manifest.get("version", 1) != 1:  # older manifests had none
        raise RecordingError(f"{path} is version {manifest['version']!r} of the manifest; this arches reads "
                             "version 1 (a newer arches wrote it?)")
    return manifest


def _count(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


# What the readers take from each bed's entry (experiment.manifest_entry writes more), and what
# each must be. A log is a plain name: a manifest must not point at files outside its folder.
_BED_FIELDS = {
    "bed": (_count, "a non-negative integer"),
    "log": (lambda v: isinstance(v, str) and v not in ("", "..") and Path(v).name == v, "a file name"),
    "status": (lambda v: isinstance(v, str), "a string"),
    "taps": (_count, "a non-negative integer"),
}


def _check_beds(path: Path, beds) -> None:
    if not isinstance(beds, list):
        raise RecordingError(f"{path}: beds must be a list, got {beds!r:.60}")
    seen: set[str] = set()  # the logs of the beds before
    for k, bed in enumerate(beds):
        if not isinstance(bed, dict):
            raise RecordingError(f"{path}: beds[{k}] must be a JSON object, got {bed!r:.60}")
        for key, (valid, what) in _BED_FIELDS.items():
            if key not in bed:
                raise RecordingError(f"{path}: beds[{k}] has no {key!r}")
            if not valid(bed[key]):
                raise RecordingError(f"{path}: beds[{k}].{key} must be {what}, got {bed[key]!r:.60}")
        # As written (experiment.manifest_entry): bed k is beds[k] and has its own log. A bed
        # listed twice was replayed twice, every row of its tables doubled.
        if bed["bed"] != k:
            raise RecordingError(f"{path}: beds[{k}] is bed {bed['bed']}: the beds are listed in order from 0")
        if bed["log"] in seen:
            raise RecordingError(f"{path}: beds[{k}] names the log {bed['log']} of an earlier bed")
        seen.add(bed["log"])


def unfinished(path: Path) -> str | None:
    """What a recording folder's manifest says is left to do (None: finished, or a single log),
    for the commands that read an unfinished recording as it stands."""
    if path.is_file():
        return None
    manifest = read_manifest(path)
    beds = manifest["beds"]
    done = sum(bed["status"] == "complete" for bed in beds)
    if manifest.get("status", "complete") == "complete" and done == len(beds):  # (older manifests: no status)
        return None
    failed = [bed["bed"] for bed in beds if bed["status"] not in ("complete", "pending", "running")]
    if failed:
        return (f"{path} did not finish: {done} of {len(beds)} beds complete, bed(s) "
                f"{', '.join(map(str, failed))} failed (see {MANIFEST})")
    return (f"{path} is not finished: {done} of {len(beds)} beds complete; continue it with "
            f"arches record --resume --out {shlex.quote(str(path))}")


def logs(path: Path) -> list[Path]:
    """The bed logs of a recording folder, or the one log file given."""
    if path.is_file():
        return [path]
    if not path.exists():
        raise RecordingError(f"{path}: no such recording or log")
    manifest = read_manifest(path)
    found = [path / bed["log"] for bed in manifest["beds"] if (path / bed["log"]).exists()]
    if not found:
        raise RecordingError(f"{path} holds no bed logs")
    return found
