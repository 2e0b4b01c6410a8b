"""The `arches` command line. Bad input gets one line on stderr and exit status 2."""
from __future__ import annotations

import argparse
import sys

from pipeline.log_reader import LogError
from pipeline.recording import RecordingError
from sim import ConfigError, Scene, Simulation, SimulationError, load_scene


class UsageError(Exception):
    """A command line that cannot be run as given."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse would print the usage block too: keep it to one line
        raise UsageError(f"{message} (see {self.prog} --help)")


def _scene(args) -> Scene:
    scene = load_scene(args.config) if args.config else Scene()
    if args.seed is not None:
        if args.seed < 0:
            raise UsageError(f"--seed must not be negative, got {args.seed}")
        scene = scene.replace(seed=args.seed)
    return scene


def cmd_demo(args) -> int:
    from pipeline.deposit import deposit

    scene = _scene(args)
    print(f"arches demo: depositing {scene.n_particles} disks in a box {scene.box_width} d wide "
          f"(seed {scene.seed}, dt = {scene.dt:g})", flush=True)
    sim = Simulation.random(scene)

    def progress(s):
        if not args.quiet and s.step % 20000 == 0:
            print(f"  t = {s.time:6.2f}  kinetic energy per disk {s.kinetic_energy() / scene.n_particles:.3g}, "
                  f"supports unchanged for {s.unchanged_steps} steps", flush=True)

    report = deposit(sim, progress=progress)
    for line in report.lines():
        print("  " + line)
    return 0


def cmd_record(args) -> int:
    from pathlib import Path

    from pipeline import recording
    from pipeline.record import TapPlan, record_bed

    scene = _scene(args)
    if args.taps < 0:
        raise UsageError(f"--taps must not be negative, got {args.taps}")
    if args.taps and not args.gamma > 0:
        raise UsageError(f"--gamma must be positive, got {args.gamma}")
    if args.frames_every < 0:
        raise UsageError(f"--frames-every must not be negative, got {args.frames_every}")
    out = Path(args.out) if args.out else Path("recordings") / f"deposit-seed{scene.seed}"
    plan = TapPlan(gammas=(args.gamma,) * args.taps, frames_every=args.frames_every)
    recording.prepare(out, args.force)
    log = out / recording.bed_log_name(0)
    manifest = {"scene": scene.to_dict(), "protocol": plan.describe(),
                "beds": [{"bed": 0, "seed": scene.seed, "log": log.name, "status": "running"}]}
    recording.write_manifest(out, manifest)
    say = (lambda *a, **k: None) if args.quiet else print
    say(f"arches record: {scene.n_particles} disks, seed {scene.seed}, deposit + {args.taps} taps -> {log}")

    def on_tap(t):
        state = "settled" if t.settled else "NOT settled (step limit)"
        say(f"  tap {t.tap} ({t.phase}, Gamma {t.gamma:.3g}): {state} after {t.settle_steps:,} steps "
            f"in {t.wall_seconds:.1f} s; {t.n_contacts} contacts, {t.n_supported} disks with two supports",
            flush=True)

    def on_progress(s, tap):
        if s.step % 500_000 < 50_000:
            say(f"    tap {tap}: t = {s.time:.1f}, supports unchanged for {s.unchanged_steps:,} steps", flush=True)

    try:
        saved = record_bed(scene, plan, log, on_tap=on_tap, on_progress=on_progress)
    except SimulationError as exc:
        manifest["beds"][0]["status"] = f"failed: {exc}"
        recording.write_manifest(out, manifest)
        raise
    manifest["beds"][0]["status"] = "complete"
    manifest["beds"][0]["taps"] = len(saved)
    recording.write_manifest(out, manifest)
    say(f"wrote {out} ({log.stat().st_size / 1024:.0f} KiB log); replay it with: arches replay {out}")
    return 0


def cmd_replay(args) -> int:
    import time
    from pathlib import Path

    from pipeline import recording
    from pipeline.replay import replay_log

    failures = 0
    for log in recording.logs(Path(args.path)):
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
        print(f"  {len(result.taps)} taps, {result.events:,} events in {wall:.2f} s: "
              + ("every digest matches" if not bad else f"{bad} digests differ") + note)
    return 1 if failures else 0


def cmd_bench(args) -> int:
    from pipeline.bench import run_benchmarks

    return run_benchmarks(quick=args.quick, skins=args.skins, only=args.only)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="arches", description="Tapped 2D beds of soft frictional disks and their arches.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    demo = sub.add_parser("demo", help="deposit a 512-disk bed and print what it measured")
    demo.add_argument("--config", help="scene TOML file (default: the paper's reference scene)")
    demo.add_argument("--seed", type=int, help="random seed (overrides the scene's)")
    demo.add_argument("--quiet", action="store_true", help="no progress lines")
    demo.set_defaults(func=cmd_demo)
    record = sub.add_parser("record", help="deposit a bed (and tap it), logging every event to MCAP")
    record.add_argument("--out", help="recording folder (default: recordings/deposit-seedN)")
    record.add_argument("--config", help="scene TOML file (default: the paper's reference scene)")
    record.add_argument("--seed", type=int, help="random seed (overrides the scene's)")
    record.add_argument("--taps", type=int, default=0, help="taps after the deposit (default 0)")
    record.add_argument("--gamma", type=float, default=1.0, help="tap intensity Gamma = A w^2, in g (default 1)")
    record.add_argument("--frames-every", type=int, default=0, metavar="K",
                        help="also log a frame every K steps (default: settled frames only)")
    record.add_argument("--force", action="store_true", help="replace an existing recording")
    record.add_argument("--quiet", action="store_true", help="no progress lines")
    record.set_defaults(func=cmd_record)
    replay = sub.add_parser("replay", help="fold a recording's events and check every digest")
    replay.add_argument("path", help="recording folder or .mcap log")
    replay.set_defaults(func=cmd_replay)
    bench = sub.add_parser("bench", help="run the benchmarks and print the figures")
    bench.add_argument("--quick", action="store_true", help="short runs (for a smoke check)")
    bench.add_argument("--skins", type=float, nargs="*", help="Verlet skins to compare (in d)")
    bench.add_argument("--only", choices=["sim", "log"], help="run one group of benchmarks")
    bench.set_defaults(func=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except (UsageError, ConfigError, SimulationError, LogError, RecordingError) as exc:
        print(f"arches: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("arches: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
