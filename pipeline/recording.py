"""A recording is one folder: manifest.json and one MCAP log per bed (DESIGN.md Sec. 7)."""
from __future__ import annotations

import json
import shlex
import shutil
from pathlib import Path

from pipeline.log_schema import program_version

MANIFEST = "manifest.json"
FORMAT = "arches-recording"  # what a manifest says first: only such folders are replaced


class RecordingError(ValueError):
    """A recording folder that cannot be used as asked (one line)."""


def bed_log_name(bed: int) -> str:
    return f"bed-{bed:03d}.mcap"


def prepare(out: Path, force: bool) -> None:
    """Create the folder; an existing non-empty one is replaced only with force, and only if it
    is a recording: --force must never delete a folder of the user's that merely has that name."""
    if out.exists() and not out.is_dir():
        raise RecordingError(f"{out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()):
        if not (out / MANIFEST).exists():
            raise RecordingError(f"{out} holds files that are not an arches recording; "
                                 "choose another --out (--force replaces recordings only)")
        manifest = read_manifest(out)  # one that cannot be read says why
        if manifest.get("format") != FORMAT:
            raise RecordingError(f"{out / MANIFEST} is not an arches manifest; choose another --out")
        if not force:
            resume = ("" if manifest.get("status") == "complete" else
                      f"continue it with arches record --resume --out {shlex.quote(str(out))}, or ")
            raise RecordingError(f"{out} already holds a recording; {resume}use --force to replace it")
        if Path.cwd().resolve().is_relative_to(out.resolve()):
            raise RecordingError(f"{out} holds the current folder; replace it from outside")
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)


def write_manifest(out: Path, manifest: dict) -> None:
    """Write the manifest atomically (a kill never leaves half a manifest)."""
    manifest = {"format": FORMAT, "version": 1, "program_version": program_version(), **manifest}
    tmp = out / (MANIFEST + ".tmp")
    tmp.write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    tmp.replace(out / MANIFEST)


def read_manifest(folder: Path) -> dict:
    try:
        manifest = json.loads((folder / MANIFEST).read_text())
    except FileNotFoundError:
        raise RecordingError(f"{folder} is not a recording (no {MANIFEST})") from None
    except (OSError, ValueError) as exc:
        raise RecordingError(f"{folder / MANIFEST} cannot be read: {exc}") from None
    if not isinstance(manifest, dict):
        raise RecordingError(f"{folder / MANIFEST} is not an arches manifest (not a JSON object)")
    return manifest


def logs(path: Path) -> list[Path]:
    """The bed logs of a recording folder, or the one log file given."""
    if path.is_file():
        return [path]
    if not path.exists():
        raise RecordingError(f"{path}: no such recording or log")
    manifest = read_manifest(path)
    found = [path / bed["log"] for bed in manifest.get("beds", []) if (path / bed["log"]).exists()]
    if not found:
        raise RecordingError(f"{path} holds no bed logs")
    return found
