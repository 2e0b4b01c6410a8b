"""The `arches` command line. Bad input gets one line on stderr and exit status 2; a file that
cannot be read or written (permissions, a full or read-only disk) gets one line and status 1.

Everything beyond argparse is imported inside main, so that a Ctrl-C while numba and pandas load
is the same one line as a Ctrl-C later.
"""
from __future__ import annotations

import argparse
import errno
import math
import shlex
import sys


# What the file system says when it refuses a path the user chose (a missing input file is
# checked, with its own message, before anything runs; ENOENT also comes from an output folder
# that cannot be made, as under /proc).
REFUSALS = {errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOSPC, errno.EDQUOT, errno.ENOTDIR,
            errno.EISDIR, errno.EEXIST, errno.ENAMETOOLONG, errno.ENOENT}


# Refusals that come without a path: a full disk met by a write, and a closed stdout (`| head`).
UNNAMED = {errno.ENOSPC, errno.EDQUOT, errno.EPIPE}


def _refusal(exc: OSError) -> bool:
    """Whether exc is the file system refusing what the user asked (one line), not a bug."""
    return exc.errno in UNNAMED or exc.errno in REFUSALS and exc.filename is not None


def _os_error(exc: OSError) -> str:
    """One line for a refusal of the file system; after a broken pipe stdout is let go quietly."""
    if exc.errno == errno.EPIPE:
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # else Python's exit flush fails again
        return "the output was closed before the end (broken pipe)"
    if exc.filename is None:
        return exc.strerror or str(exc)
    where = exc.filename if exc.filename2 is None else f"{exc.filename} -> {exc.filename2}"
    return f"{where}: {exc.strerror}"


class UsageError(Exception):
    """A command line that cannot be run as given."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (`kill PID`), handled as Ctrl-C is: every completed tap kept, the resume printed."""


def _on_sigterm(signum, frame):
    raise Terminated()


def _stopped(exc: KeyboardInterrupt) -> tuple[str, int]:
    """How a stop by the user is named, and its exit status (128 + the signal, as a shell has it)."""
    return ("terminated", 143) if isinstance(exc, Terminated) else ("interrupted", 130)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse would print the usage block too: keep it to one line
        if message.endswith("expected one argument"):  # what argparse says of --taps -1:2, too
            message += " (a value that starts with '-' is written --flag=VALUE)"
        raise UsageError(f"{message} (see {self.prog} --help)")


def _plural(n: int, noun: str) -> str:
    return f"{n:,} {noun}{'' if n == 1 else 's'}"


def _path(text: str) -> str:
    """argparse type of every path argument: a path, not an empty string (which, for an --out,
    would mean the default; given as an input, "" is the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must not be empty")  # for a flag: leave it out for the default
    return text


def _seed(text: str) -> int:
    """argparse type of every --seed: a non-negative integer."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid int value: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must not be negative, got {value}")
    return value


def _scene(args):
    """The scene of --config: a scene file, or an experiment file (whose [scene] is taken)."""
    from pathlib import Path

    from pipeline.protocols import experiment_from_dict
    from sim import Scene
    from sim.config import read_toml
    from sim.scene import scene_of_file

    if not args.config:
        scene = Scene()
    else:
        data = read_toml(args.config)  # read once: the file is the same for both questions
        if {"protocol", "name"} & set(data):
            scene = experiment_from_dict(data, args.config, Path(args.config).stem).scene
        else:
            scene = scene_of_file(data, args.config)
    return scene.replace(seed=args.seed) if args.seed is not None else scene


def cmd_demo(args) -> int:
    from pathlib import Path

    from pipeline.demo import run_demo

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    try:
        return run_demo(Path(args.out), workers=args.workers, quiet=args.quiet)
    except KeyboardInterrupt as exc:
        how, status = _stopped(exc)
        out = shlex.quote(args.out)
        print(f"arches: {how}; run the demo again to start over, or continue its recording with "
              f"arches record --resume --out {out} and then arches replay, report and view {out}", file=sys.stderr)
        return status


def cmd_deposit(args) -> int:
    from pipeline.deposit import MAX_TIME as DEPOSIT_MAX_TIME, deposit
    from sim import Simulation

    scene = _scene(args)
    print(f"arches deposit: {scene.n_particles} disks in a box {scene.box_width} d wide "
          f"(seed {scene.seed}, dt = {scene.dt:g})", flush=True)
    sim = Simulation.random(scene)

    def progress(s):
        if not args.quiet and s.step % 20000 == 0:
            print(f"  t = {s.time:6.2f}  kinetic energy per disk {s.kinetic_energy() / scene.n_particles:.3g}, "
                  f"supports unchanged for {s.unchanged_steps} steps", flush=True)

    report = deposit(sim, progress=progress)
    for line in report.lines():
        print("  " + line)
    if not report.at_rest:  # a deposit that never settled has not done its job
        print(f"arches: the bed did not settle within {DEPOSIT_MAX_TIME:g} sqrt(d/g)", file=sys.stderr)
        return 1
    return 0


def cmd_record(args) -> int:
    import os
    from dataclasses import replace
    from pathlib import Path

    from pipeline import recording
    from pipeline.beds import bed_tasks
    from pipeline.experiment import check_executor, check_resumable, experiment_of_manifest, processes, run_experiment
    from pipeline.protocols import Experiment, Protocol, branch_tap, load_experiment, load_preset
    from sim import Scene

    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        raise UsageError(f"--workers must be at least 1, got {workers}")
    if args.scheduler and args.executor != "dask":
        raise UsageError("--scheduler is the address of a Dask scheduler: give --executor dask too")
    if args.gamma is not None and args.taps is None and not args.resume:
        raise UsageError("--gamma is the Gamma of --taps: give --taps too")
    if args.resume:
        given = [flag for flag, value in (("--preset", args.preset), ("--config", args.config),
                                          ("--taps", args.taps), ("--gamma", args.gamma), ("--seed", args.seed),
                                          ("--frames-every", args.frames_every)) if value is not None]
        if given:
            raise UsageError("--resume continues the recording as its manifest describes it: "
                             f"drop {', '.join(given)}")
        if args.force:
            raise UsageError("--resume keeps the recording and --force replaces it: give one of them")
        if not args.out:
            raise UsageError("--resume needs --out, the recording to continue")
        out = Path(args.out)
        manifest = recording.read_manifest(out)  # checks the manifest and every complete bed's log
        experiment = experiment_of_manifest(out, manifest)
        # Status "running" with every bed complete: killed before its last manifest write, which
        # run_experiment makes (and removes the progress files) when it finds nothing to run.
        if manifest.get("status") == "complete" and all(bed["status"] == "complete" for bed in manifest["beds"]):
            print(f"arches record: {out} is complete: nothing to resume")
            return 0
        _held = recording.lock(out)  # held (open) until the command ends
        check_resumable(bed_tasks(experiment, out), manifest)  # before any output: a refusal is the only line
    else:
        if args.preset and args.config:
            raise UsageError("give --preset or --config, not both")
        if args.preset:
            experiment = load_preset(args.preset)
        elif args.config:
            experiment = load_experiment(args.config)
        else:
            experiment = Experiment(Scene(), Protocol(kind="deposit", constant_gammas=()), "deposit")
        if args.taps is not None:
            if args.taps < 1:
                raise UsageError(f"--taps must be at least 1, got {args.taps}")
            gamma = 1.0 if args.gamma is None else args.gamma
            if not 0 < gamma < math.inf:
                raise UsageError(f"--gamma must be positive and finite, got {gamma}")
            # Which taps, not how each is run: beds, omega, the settle criterion, max_tap_steps and
            # frames_every stay those of --config.
            experiment = Experiment(experiment.scene, replace(
                experiment.protocol, kind="taps", constant_gammas=(gamma,), constant_taps=args.taps), experiment.name)
        if args.seed is not None:
            experiment = Experiment(experiment.scene.replace(seed=args.seed), experiment.protocol, experiment.name)
        if args.frames_every is not None:
            if args.frames_every < 0:
                raise UsageError(f"--frames-every must not be negative, got {args.frames_every}")
            experiment = Experiment(experiment.scene, replace(experiment.protocol, frames_every=args.frames_every),
                                    experiment.name)
        out = Path(args.out) if args.out else Path("recordings") / experiment.name
    # Last of the checks, since it may wait for dask's connection timeout; before the folder is
    # made or replaced, so that an unreachable scheduler changes nothing.
    if args.executor == "dask" and args.scheduler and not args.quiet:
        print(f"arches record: connecting to the Dask scheduler at {args.scheduler} "
              "(dask gives up after its connect timeout, 30 s by default)", flush=True)
    check_executor(args.executor, args.scheduler, reach=True)
    if not args.resume:  # the lock is held (open) until the command ends
        _held = recording.claim(out, lambda: recording.prepare(out, args.force), replacing=args.force)
    say = (lambda *a, **k: None) if args.quiet else print  # --quiet: no progress lines
    p = experiment.protocol
    # Every log is numbered as a bed (bed-NNN.mcap), a constant-Gamma run's too: say which are which.
    logs = len(bed_tasks(experiment, out))
    runs = logs - p.beds
    runs_text = f" and {runs} constant-Gamma run(s) from them (logs bed-{p.beds:03d} on)" if runs else ""
    if runs:  # a run taps at the Gamma of the ramp's configuration it starts from (pipeline.beds)
        starts = {g: branch_tap(p, g).gamma for g in p.constant_gammas}
        moved = [f"{g:g} -> {start:.4g}" for g, start in starts.items()
                 if not math.isclose(start, g, rel_tol=1e-9)]  # 3 x 0.1 is not 0.3
        runs_text += f", at the ramp's Gamma nearest each asked ({', '.join(moved)})" if moved else ""
    print(f"arches record: {experiment.name}: {experiment.scene.n_particles} disks, {p.kind}, {p.beds} bed(s) "
        f"from seed {experiment.scene.seed}{runs_text}, {processes(workers, logs)} worker(s) ({args.executor}) -> {out}"
        + (" (resuming)" if args.resume else ""), flush=True)
    try:
        outcomes = run_experiment(experiment, out, workers=workers, executor=args.executor,
                                  scheduler=args.scheduler, resume=args.resume,
                                  report=lambda line: say(line, flush=True))
    except (KeyboardInterrupt, OSError) as exc:
        if isinstance(exc, OSError) and not _refusal(exc):
            raise
        caveat = ("; beds already running on the Dask cluster go on until their tap limit: wait for "
                  "them or restart its workers first") if args.executor == "dask" else ""
        how, status = _stopped(exc) if isinstance(exc, KeyboardInterrupt) else (f"error: {_os_error(exc)}", 1)
        if not (out / recording.MANIFEST).is_file():  # stopped before the first manifest write
            print(f"arches: {how}; nothing was recorded in {out}", file=sys.stderr)
            return status
        print(f"arches: {how}; every completed tap is kept: continue with "
              f"arches record --resume --out {shlex.quote(str(out))}{caveat}", file=sys.stderr)
        return status
    failed = [o for o in outcomes if o.status != "complete"]
    for o in failed:
        print(f"arches: bed {o.bed}: {o.status}", file=sys.stderr)
    print(f"wrote {out}; replay it with: arches replay {out}")
    return 1 if failed else 0


def cmd_replay(args) -> int:
    import time
    from pathlib import Path

    from pipeline import recording
    from pipeline.replay import replay_log

    if not args.no_tables:  # before the replay, which may take minutes
        from pipeline.tables import tables_folder

        tables = tables_folder(Path(args.path))
        if tables.parent.exists() and not tables.parent.is_dir():  # a log named without .mcap is its own folder's name
            raise UsageError(f"{args.path}: a log's tables go to a folder named after it without its suffix, "
                             f"which is {tables.parent} itself here: rename the log to end in .mcap, "
                             "or give --no-tables")
        if tables.is_dir() and any(tables.iterdir()) and not args.force:
            raise UsageError(f"{tables} exists; use --force to replace the tables, or --no-tables to only check")
    failures = 0
    logs = recording.logs(Path(args.path))
    left = recording.unfinished(Path(args.path))
    if left:
        print(f"arches: warning: {left}; this replay reads what its logs hold so far", file=sys.stderr)
    for log in logs:
        print(f"arches replay: {log}")
        t0 = time.perf_counter()

        def on_tap(t):
            check = "digest ok" if t.digest_ok else "DIGEST MISMATCH"
            n_arches = len(t.arches)
            state = "settled" if t.settled else "unsettled"
            print(f"  tap {t.tap} ({t.phase}, Gamma {t.gamma:.3g}, {state}): {t.n_contacts} contacts, "
                  f"{t.n_supported} supported disks, {n_arches} arches; {check}", flush=True)

        result = replay_log(log, on_tap=on_tap)
        wall = time.perf_counter() - t0
        bad = sum(not t.digest_ok for t in result.taps)
        failures += bad
        note = "; the log is cut short after its last complete tap" if result.truncated else ""
        planned = result.run.get("schedule")
        if isinstance(planned, int) and len(result.taps) < planned:
            note += f"; the bed stopped after {len(result.taps)} of its {planned} saved configurations"
        print(f"  {_plural(len(result.taps), 'saved configuration')}, {result.events:,} events in {wall:.2f} s: "
              + ("every digest matches" if not bad else f"{_plural(bad, 'digest')} differ{'s' if bad == 1 else ''}")
              + note)
    if failures:
        if not args.no_tables:
            print("arches: no tables written: the events do not rebuild every saved configuration "
                  "(a damaged log, or one written by a different program)", file=sys.stderr)
        return 1
    if not args.no_tables:
        from pipeline.tables import recording_tables, write_tables

        t0 = time.perf_counter()
        paths = write_tables(Path(args.path), recording_tables(Path(args.path), static=not args.no_static))
        print(f"tables ({time.perf_counter() - t0:.1f} s): " + ", ".join(str(p) for p in paths.values()))
    return 0


def cmd_static(args) -> int:
    from pathlib import Path

    from pipeline.static_positions import analyse

    path = Path(args.positions)
    if path.is_dir():
        raise UsageError(f"{path} is a folder, not a CSV or parquet file of positions")
    if not 0 < args.box_width < math.inf:
        raise UsageError(f"--box-width must be positive and finite, got {args.box_width}")
    if not 0 <= args.tolerance < 0.5:
        raise UsageError(f"--tolerance must lie in [0, 0.5), got {args.tolerance}")
    if not 0 < args.diameter < math.inf:
        raise UsageError(f"--diameter must be positive and finite, got {args.diameter}")
    out = Path(args.out) if args.out else path.with_name(path.stem + "-static")
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out} exists and is not a folder; --out names the folder for tables/")
    if (out / "manifest.json").exists():  # its tables are replay's: two of five replaced made a set no reader can use
        raise UsageError(f"{out} is a recording, whose tables replay writes: give static a folder of its own")
    if (out / "tables").exists() and not args.force:
        raise UsageError(f"{out / 'tables'} exists; use --force to replace it")
    paths = analyse(path, args.box_width, args.tolerance, args.diameter, args.seed, out, args.criterion)
    print(f"arches static: {path} -> " + ", ".join(str(p) for p in paths.values()))
    return 0


def cmd_report(args) -> int:
    from pathlib import Path

    from pipeline import recording
    from pipeline.report import make_report

    folder = Path(args.path)
    if not folder.is_dir():
        raise UsageError(f"{folder} is not a recording folder")
    if not (folder / recording.MANIFEST).exists():
        raise UsageError(f"{folder} is not a recording (no {recording.MANIFEST}): report reads a recording's tables")
    left = recording.unfinished(folder)
    if left:
        print(f"arches: warning: {left}; this report shows what it holds so far", file=sys.stderr)
    paths = make_report(folder, force=args.force)
    print(f"arches report: {len(paths) - 1} figures in {folder / 'figures'}, summary in {paths[-1]}")
    return 0


def cmd_view(args) -> int:
    import os
    import shutil
    import subprocess
    import time
    from pathlib import Path

    from pipeline.rerun_view import parse_taps, write_rrd

    source = Path(args.path)
    try:
        parse_taps(args.taps)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    default = (source / f"{source.name}.rrd") if source.is_dir() else source.with_suffix(".rrd")
    out = Path(args.out) if args.out else default
    if out.is_dir():
        raise UsageError(f"{out} is a folder; --out names the .rrd file")
    if out.suffix != ".rrd":  # the viewer tells a recording by its suffix
        raise UsageError(f"--out {out}: a Rerun recording's name ends in .rrd")
    try:
        str(out.resolve()).encode("utf-8")
    except UnicodeEncodeError:  # a name's bytes that are not UTF-8 (surrogate escapes)
        raise UsageError(f"{str(out)!r} is not valid UTF-8, which rerun needs of a path: give another --out") from None
    if out.exists() and not args.force:
        raise UsageError(f"{out} exists; use --force to replace it")
    t0 = time.perf_counter()
    info = write_rrd(source, out, taps=args.taps, supports=args.supports)
    print(f"arches view: {info['beds']} log(s), {info['frames']} frames -> {out} "
          f"({out.stat().st_size / 1024:,.0f} KiB, {time.perf_counter() - t0:.1f} s)")
    local = Path(sys.executable).parent / "rerun"  # the viewer ships in the rerun-sdk wheel
    viewer = str(local) if local.exists() else shutil.which("rerun")
    # On Linux the viewer needs an X or Wayland display: without one it fails after we return,
    # having said nothing useful (a winit EventLoopError).
    display = not sys.platform.startswith("linux") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if args.spawn and viewer and display:
        subprocess.Popen([viewer, str(out)])
    else:
        why = ("  (the viewer comes with pip install rerun-sdk)" if not viewer else
               "  (--spawn: no display here, neither DISPLAY nor WAYLAND_DISPLAY is set)" if args.spawn else "")
        print(f"open it with: rerun {out}{why}")
    return 0


def cmd_bench(args) -> int:
    from pathlib import Path

    if args.compare is not None:
        from pipeline.bench_compare import CompareError, bench_compare

        if args.only or args.write or args.skins is not None:
            raise UsageError("--compare runs on its own (without --only, --write or --skins)")
        try:
            bench_compare(Path(args.compare), quick=args.quick)
        except CompareError as exc:
            raise UsageError(str(exc)) from None
        return 0
    from pipeline.bench import run_benchmarks

    return run_benchmarks(quick=args.quick, skins=args.skins, only=args.only,
                          write=Path(args.write) if args.write else None)


def build_parser() -> argparse.ArgumentParser:
    from pipeline.log_schema import program_version

    parser = _Parser(prog="arches", description="Tapped 2D beds of soft frictional disks and their arches.")
    parser.add_argument("--version", action="version", version=f"arches {program_version()}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    demo = sub.add_parser("demo", help="record the quick preset, replay it and say where everything went")
    demo.add_argument("--out", type=_path, default="recordings/demo", help="folder (default recordings/demo; replaced "
                      "only if an earlier demo wrote it)")
    demo.add_argument("--workers", type=int, help="processes (default: all cores)")
    demo.add_argument("--quiet", action="store_true", help="no progress lines")
    demo.set_defaults(func=cmd_demo)
    dep = sub.add_parser("deposit", help="deposit one bed (no log) and print what it measured")
    dep.add_argument("--config", type=_path, help="scene or experiment TOML file, whose [scene] is used "
                     "(default: the paper's reference scene)")
    dep.add_argument("--seed", type=_seed, help="random seed (overrides the scene's)")
    dep.add_argument("--quiet", action="store_true", help="no progress lines")
    dep.set_defaults(func=cmd_deposit)
    record = sub.add_parser("record", help="run an experiment (deposit, taps, annealing), logging every event")
    record.add_argument("--preset", help="quick, figures, paper or fast (see README)")
    record.add_argument("--config", type=_path, help="experiment TOML: [scene] and [protocol] tables")
    record.add_argument("--out", type=_path, help="recording folder (default: recordings/NAME)")
    record.add_argument("--seed", type=_seed, help="seed of the first bed (overrides the scene's)")
    record.add_argument("--taps", type=int, help="instead of the protocol's taps: the deposit, then this many "
                        "taps (its other settings, such as beds and the settle criterion, are kept)")
    record.add_argument("--gamma", type=float, help="Gamma = A w^2 of those taps, in g (default 1)")
    record.add_argument("--workers", type=int, help="beds run in this many processes (default: all cores)")
    record.add_argument("--executor", choices=["local", "dask"], default="local",
                        help="local processes, or a Dask cluster (with --scheduler)")
    record.add_argument("--scheduler", help="address of the Dask scheduler, e.g. tcp://host:8786")
    record.add_argument("--resume", action="store_true", help="continue the recording in --out")
    record.add_argument("--frames-every", type=int, metavar="K",
                        help="also log a frame every K steps (default: the protocol's, settled frames only)")
    record.add_argument("--force", action="store_true", help="replace an existing recording")
    record.add_argument("--quiet", action="store_true", help="no progress lines")
    record.set_defaults(func=cmd_record)
    replay = sub.add_parser("replay", help="fold a recording's events and check every digest")
    replay.add_argument("path", type=_path, help="recording folder (tables go to PATH/tables/) or one .mcap log "
                        "(tables go to LOG/tables/, beside it)")
    replay.add_argument("--no-tables", action="store_true", help="only check the digests")
    replay.add_argument("--no-static", action="store_true", help="skip the static criteria (faster)")
    replay.add_argument("--force", action="store_true", help="replace the tables a replay wrote before")
    replay.set_defaults(func=cmd_replay)
    view = sub.add_parser("view", help="a Rerun recording (.rrd) of a recording or log")
    view.add_argument("path", type=_path, help="recording folder or .mcap log")
    view.add_argument("--taps", help="A:B, the saved configurations from tap A up to (not including) B")
    view.add_argument("--out", type=_path, help="the .rrd file (default: RECORDING/NAME.rrd or LOG.rrd)")
    view.add_argument("--supports", action="store_true", help="also draw each disk's support links as arrows")
    view.add_argument("--spawn", action="store_true", help="open the viewer when one is installed")
    view.add_argument("--force", action="store_true", help="replace an existing .rrd")
    view.set_defaults(func=cmd_view)
    report = sub.add_parser("report", help="the paper's figures and report.md from a recording's tables")
    report.add_argument("path", type=_path, help="recording folder (after arches replay)")
    report.add_argument("--force", action="store_true", help="replace an existing report.md and figures/")
    report.set_defaults(func=cmd_report)
    static = sub.add_parser("static", help="arches of a configuration without history (CSV or parquet of x, y)")
    static.add_argument("positions", type=_path, help="CSV or parquet file with columns x, y and optionally diameter")
    static.add_argument("--box-width", type=float, required=True, help="width of the box, same unit as x")
    static.add_argument("--tolerance", type=float, default=0.05,
                        help="contact when centres are closer than d (1 + tolerance) (default 0.05)")
    static.add_argument("--diameter", type=float, default=1.0, help="disk diameter when there is no column (1)")
    static.add_argument("--criterion", choices=["random", "lowest"], default="random",
                        help="supports written to the particles table (default random; the arches table has both)")
    static.add_argument("--seed", type=_seed, default=0, help="seed of the random criterion (default 0)")
    static.add_argument("--out", type=_path, help="folder for tables/ (default: POSITIONS-static next to the file)")
    static.add_argument("--force", action="store_true", help="replace existing tables")
    static.set_defaults(func=cmd_static)
    bench = sub.add_parser("bench", help="run the benchmarks and print the figures")
    bench.add_argument("--quick", action="store_true", help="short runs (for a smoke check)")
    bench.add_argument("--skins", type=float, nargs="*", help="Verlet skins to compare (in d)")
    from pipeline.bench import GROUPS

    bench.add_argument("--only", nargs="+", choices=GROUPS, metavar="GROUP",
                       help=f"run these groups only ({', '.join(GROUPS)})")
    bench.add_argument("--write", metavar="FILE.md",
                       help="replace each group's section of this Markdown file (docs/benchmarks.md)")
    bench.add_argument("--compare", metavar="DIR", help="time this checkout side by side against another "
                       "checkout of arches (e.g. a git worktree of an older commit)")
    bench.set_defaults(func=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    import signal

    # A file name's bytes that are not UTF-8 are printed back as they are, under any locale
    # (under a strict one printing such a path was a UnicodeEncodeError).
    if hasattr(sys.stdout, "reconfigure"):
        sys.stdout.reconfigure(errors="surrogateescape")

    before = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _run(argv)
    except KeyboardInterrupt as exc:
        how, status = _stopped(exc)
        print(f"arches: {how}", file=sys.stderr)
        return status
    finally:
        signal.signal(signal.SIGTERM, before)


def _run(argv: list[str] | None) -> int:
    from pipeline.experiment import ExperimentError
    from pipeline.log_reader import LogError
    from pipeline.recording import RecordingError
    from pipeline.report import ReportError
    from pipeline.static_positions import PositionsError
    from sim import ConfigError, SimulationError

    try:
        args, extra = build_parser().parse_known_args(argv)
        if extra:  # parse_args would leave these to the top parser, whose help does not list them
            raise UsageError(f"unrecognized arguments: {' '.join(extra)} (see arches {args.command} --help)")
        return args.func(args)
    except (UsageError, ConfigError, SimulationError, LogError, RecordingError, ExperimentError,
            PositionsError, ReportError) as exc:
        print(f"arches: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if not _refusal(exc):
            raise  # not a path the user gave being refused: a bug, whose traceback is wanted
        print(f"arches: error: {_os_error(exc)}", file=sys.stderr)
        return 1
    except MemoryError:
        print("arches: error: out of memory (a smaller scene or fewer workers?)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
