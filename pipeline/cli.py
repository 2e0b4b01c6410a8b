"""The `arches` command line. Bad input gets one line on stderr and exit status 2."""
from __future__ import annotations

import argparse
import sys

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
            print(f"  t = {s.time:6.2f}  kinetic energy per disk {s.kinetic_energy() / scene.n_particles:.3g}",
                  flush=True)

    report = deposit(sim, progress=progress)
    for line in report.lines():
        print("  " + line)
    return 0


def cmd_bench(args) -> int:
    from pipeline.bench import run_benchmarks

    return run_benchmarks(quick=args.quick, skins=args.skins)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="arches", description="Tapped 2D beds of soft frictional disks and their arches.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    demo = sub.add_parser("demo", help="deposit a 512-disk bed and print what it measured")
    demo.add_argument("--config", help="scene TOML file (default: the paper's reference scene)")
    demo.add_argument("--seed", type=int, help="random seed (overrides the scene's)")
    demo.add_argument("--quiet", action="store_true", help="no progress lines")
    demo.set_defaults(func=cmd_demo)
    bench = sub.add_parser("bench", help="run the benchmarks and print the figures")
    bench.add_argument("--quick", action="store_true", help="short runs (for a smoke check)")
    bench.add_argument("--skins", type=float, nargs="*", help="Verlet skins to compare (in d)")
    bench.set_defaults(func=cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except (UsageError, ConfigError, SimulationError) as exc:
        print(f"arches: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("arches: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
