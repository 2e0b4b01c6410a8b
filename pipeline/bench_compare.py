"""Side-by-side speed of this checkout against another one (`arches bench --compare DIR`).

On a shared VM best-of-N timings of one build swing by tens of percent within minutes, which
hides the 5-20% a kernel change is worth. Here two processes, one per checkout, each hold the
same scene and alternate short chunks of steps (this checkout first on odd rounds, the other
on even ones), so that the machine's slow spells hit both alike; the figure is the median of
the paired ratios of CPU seconds. Comparing a checkout with a copy of itself gives the
harness's own spread. Each process also reports a digest of its final positions, which says
whether the change left the trajectory bitwise the same.

The worker is a script passed to `python -c`, not a module of either checkout, so that any
checkout with the public Simulation API can be compared (older ones have no bench_compare).
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
from pathlib import Path

# (label, phase, supports and events on): the reference scene, seed 1; the dense bed after its
# deposit, as a recording runs it and plain; the first steps of the fall from the random start.
MODES = (("dense, supports + events", "dense", True), ("dense, plain", "dense", False),
         ("falling, supports + events", "falling", True))
CHUNK_STEPS = 1000
ROUNDS, QUICK_ROUNDS = 100, 10

WORKER = r'''
import hashlib, signal, sys, time
signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the coordinator's to handle
from sim.scene import Scene
from sim.simulation import Simulation
phase, tracked = sys.argv[1], sys.argv[2] == "1"
scene = Scene()
if phase == "dense":
    bed = Simulation.random(scene, seed=1, supports=True)
    bed.run_until_settled(2_000_000)
    sim = Simulation.from_checkpoint(scene, bed.checkpoint(), supports=tracked, events=tracked)
else:
    start = Simulation.random(scene, seed=1)
    initial = start.positions, start.velocities
    sim = Simulation(scene, *initial, supports=tracked, events=tracked)
print("ready", flush=True)
for line in sys.stdin:
    n = int(line)
    if phase == "falling":  # every chunk replays the same stretch of the fall
        sim = Simulation(scene, *initial, supports=tracked, events=tracked)
    t0 = time.process_time()
    sim.run(n)
    seconds = time.process_time() - t0
    if tracked:
        sim.take_events()
    print(seconds, flush=True)
print(hashlib.sha256(sim.positions.tobytes()).hexdigest()[:16], flush=True)
'''


class CompareError(ValueError):
    """A checkout that cannot be compared; one line."""


def _checkout(path: Path) -> Path:
    path = Path(path).resolve()
    if not (path / "sim" / "simulation.py").is_file():
        raise CompareError(f"{path} is not an arches checkout (no sim/simulation.py)")
    return path


class _Worker:
    """One checkout's process; every reply is one line, and a missing one means it died."""

    def __init__(self, root: Path, phase: str, tracked: bool):
        env = dict(os.environ, PYTHONPATH=str(root))
        self.root = root
        self.proc = subprocess.Popen([sys.executable, "-c", WORKER, phase, "1" if tracked else "0"], cwd=root,
                                     env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def _reply(self) -> str:
        line = self.proc.stdout.readline()
        if not line:
            raise CompareError(f"the benchmark process of {self.root} stopped (its error is above)")
        return line.strip()

    def ready(self) -> None:
        if self._reply() != "ready":
            raise CompareError(f"the benchmark process of {self.root} did not start")

    def run(self, steps: int) -> float:
        try:
            self.proc.stdin.write(f"{steps}\n")
            self.proc.stdin.flush()
        except BrokenPipeError:
            raise CompareError(f"the benchmark process of {self.root} stopped (its error is above)") from None
        return float(self._reply())

    def finish(self) -> str:
        self.proc.stdin.close()
        digest = self._reply()
        self.proc.wait()
        return digest

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()


def compare(other: Path, quick: bool = False, modes=MODES, report=print) -> list[dict]:
    """For each mode: this checkout's and the other's best us per step, the median ratio of
    paired chunks (other / this: above 1 means this checkout is faster) and the digests."""
    here, other = _checkout(Path(__file__).parent.parent), _checkout(other)
    rounds = QUICK_ROUNDS if quick else ROUNDS
    results = []
    for label, phase, tracked in modes:
        report(f"  {label}: starting both processes" + (" (each deposits the bed first)" if phase == "dense" else ""))
        workers = {"this": _Worker(here, phase, tracked), "other": _Worker(other, phase, tracked)}
        try:
            for w in workers.values():  # both started before either is waited for: they prepare side by side
                w.ready()
            times = {"this": [], "other": []}
            for r in range(rounds):
                for name in ("this", "other") if r % 2 else ("other", "this"):
                    times[name].append(workers[name].run(CHUNK_STEPS))
            digests = {name: w.finish() for name, w in workers.items()}
        finally:
            for w in workers.values():
                w.kill()
        ratios = [b / a for a, b in zip(times["this"], times["other"])]
        results.append({"mode": label, "this_us": 1e6 * min(times["this"]) / CHUNK_STEPS,
                        "other_us": 1e6 * min(times["other"]) / CHUNK_STEPS, "ratio": statistics.median(ratios),
                        "same": digests["this"] == digests["other"], "rounds": rounds})
    return results


def bench_compare(other: Path, quick: bool = False) -> None:
    results = compare(other, quick)
    here = Path(__file__).parent.parent.resolve()
    print()
    print(f"compare: this checkout ({here}) against {Path(other).resolve()}, reference scene, seed 1; two "
          f"processes alternate chunks of {CHUNK_STEPS} steps, {results[0]['rounds']} rounds each, CPU time.")
    print()
    print("| scene | this checkout, us per step (best) | other, us per step (best) | other / this, median of paired "
          "chunks | final positions |")
    print("|---|---|---|---|---|")
    for r in results:
        print(f"| {r['mode']} | {r['this_us']:.2f} | {r['other_us']:.2f} | {r['ratio']:.3f} | "
              f"{'bitwise the same' if r['same'] else 'differ'} |")
    print()
    print("Above 1: this checkout is faster. Compare a checkout with a copy of itself (git worktree add) to "
          "see the harness's own spread on the machine at hand.")
