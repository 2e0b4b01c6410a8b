"""`arches demo` (what `make demo` runs): the quick preset recorded, replayed and summarised."""
from __future__ import annotations

import os
import re
import time
from pathlib import Path

from pipeline import recording
from pipeline.beds import bed_tasks
from pipeline.experiment import processes, run_experiment
from pipeline.protocols import load_preset
from pipeline.replay import replay_log

MADE_BY = "arches demo"


def _own(out: Path) -> re.Pattern:
    """Every path (relative to out) that a demo writes into out, by its exact name, with what a
    kill leaves (.tmp, .partial, figures.tmp/, a resume's and the progress files); anything
    else there is the user's, a supports.rrd or a my_fit.parquet too."""
    from pipeline.report import FIGURES
    from pipeline.tables import SCHEMAS

    figures = "|".join(map(re.escape, FIGURES))
    tables = "|".join(map(re.escape, SCHEMAS))
    return re.compile(rf"({re.escape(recording.LOCK)}|manifest\.json(\.tmp)?|bed-\d{{3}}\.(mcap|progress\.jsonl|resume\.mcap)"
                      rf"|report\.md(\.tmp)?|{re.escape(out.name)}\.rrd(\.partial)?|tables|tables/({tables})\.parquet(\.tmp)?"
                      rf"|figures(\.tmp)?|figures(\.tmp)?/({figures}))")


def prepare_demo_folder(out: Path) -> None:
    """Remove an earlier demo's outputs, never anything else: a folder that holds anything the
    demo did not write is refused, as a recording without --force is."""
    if out.exists() and not out.is_dir():
        raise recording.RecordingError(f"{out} exists and is not a folder; pass another --out")
    if out.exists() and any(out.iterdir()):
        try:
            made_by = recording.manifest_of(out).get("made_by")
        except recording.RecordingError:
            made_by = None
        if made_by != MADE_BY:
            raise recording.RecordingError(f"{out} exists and was not written by arches demo; "
                                           "move it away or choose another --out")
        entries = sorted(out.rglob("*"))
        own = _own(out)
        foreign = [e for e in entries if e.is_symlink() or not own.fullmatch(e.relative_to(out).as_posix())]
        if foreign:
            raise recording.RecordingError(f"{out} holds {foreign[0].relative_to(out)}, which arches demo did not "
                                           "write: move it away or choose another --out")
        for entry in reversed(entries):  # files before the folders that hold them
            entry.rmdir() if entry.is_dir() else entry.unlink()
    out.mkdir(parents=True, exist_ok=True)


def run_demo(out: Path, workers: int | None = None, quiet: bool = False) -> int:
    say = (lambda *a, **k: None) if quiet else print  # progress lines; the first and the outputs always print
    experiment = load_preset("quick")
    # A demo being recorded is not replaced; the lock is held (open) until the demo ends.
    _held = recording.claim(out, lambda: prepare_demo_folder(out), replacing=True)
    workers = workers or os.cpu_count() or 1
    p = experiment.protocol
    print(f"arches demo: the quick preset, {p.beds} beds of {experiment.scene.n_particles} disks: deposit, "
        f"Gamma up to {p.gamma_max} and back in steps of {p.delta_gamma}, then {p.constant_taps} taps at "
        f"each of {', '.join(map(str, p.constant_gammas))} "
        f"({processes(workers, len(bed_tasks(experiment, out)))} workers)", flush=True)
    t0 = time.perf_counter()
    outcomes = run_experiment(experiment, out, workers=workers, report=lambda line: say(line, flush=True),
                              manifest_extra={"made_by": MADE_BY})
    recorded = time.perf_counter() - t0
    failed = [o for o in outcomes if o.status != "complete"]
    say(f"recorded in {recorded:.0f} s; replaying every log and checking its digests")
    ok = True
    for log in recording.logs(out):
        result = replay_log(log)
        ok &= result.ok
        first, last = result.taps[0], result.taps[-1]
        say(f"  {log.name}: {len(result.taps)} configurations, {result.events:,} events, "
            f"{'every digest matches' if result.ok else 'DIGESTS DIFFER'}; last (Gamma {last.gamma:.3g}): "
            f"{last.n_contacts} contacts, {len(last.arches)} arches (first: {len(first.arches)})")
    from pipeline.tables import recording_tables, write_tables

    from pipeline.report import make_report

    from pipeline.rerun_view import write_rrd

    paths = write_tables(out, recording_tables(out))
    figures = make_report(out)
    rrd = write_rrd(out, out / f"{out.name}.rrd")["path"]
    print(f"outputs: {out}/manifest.json, {out}/bed-*.mcap (MCAP logs; `rerun mcap info` shows them),")
    print(f"         {out}/tables/ ({', '.join(p.name for p in paths.values())}),")
    print(f"         {out}/figures/ ({len(figures) - 1} figures) and {figures[-1]},")
    print(f"         {rrd} (Rerun recording: `rerun {rrd}`)")
    return 0 if ok and not failed else 1
