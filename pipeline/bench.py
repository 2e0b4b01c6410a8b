"""Benchmarks on the reference scene (`arches bench`, `make bench`), in groups:

- sim: steps/s and particle-steps/s in the falling phase and in the dense settled bed, the time
  to settle a deposit, for several Verlet skins (a skin near zero is a cell list every step);
- features: the cost of each feature (friction, rotation, support tracking, events, a moving
  box, frames in the log), each kernel variant compiled without what it does not use;
- log: recording every topic against the same run unlogged, events and bytes per tap, replay
  speed against simulation speed;
- taps: taps per hour with one and two workers, steps per tap against Gamma, and the
  projected wall time of the `paper`, `fast` and `figures` presets (pipeline/projection.py);
- view: .rrd conversion; lammps: the peer comparison (pipeline/bench_lammps.py);
  accuracy: run time against error (pipeline/bench_accuracy.py); growth: 512 to 32,768
  disks (pipeline/bench_growth.py); stress: long stability runs (pipeline/bench_stress.py).

With --write FILE each group's Markdown replaces its own section of FILE (docs/benchmarks.md),
so one group can be rerun without the others. `arches bench --compare DIR` (pipeline/bench_compare.py)
times this checkout side by side against another one instead.
"""
from __future__ import annotations

import contextlib
import dataclasses
import datetime
import io
import os
import platform
import re
import sys
import time
from pathlib import Path

import numba
import numpy as np

from pipeline.deposit import deposit
from sim import Scene, Simulation, SineTap

DEFAULT_SKINS = (1e-6, 0.1, 0.2, 0.3, 0.5)  # a skin near zero: a cell list every step


def machine() -> str:
    """The CPU, as /proc/cpuinfo names it, and the software that the figures depend on."""
    model = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            fields = dict(line.split(":", 1) for line in f.read().split("\n\n")[0].splitlines() if ":" in line)
        fields = {key.strip(): value.strip() for key, value in fields.items()}
        model = fields.get("model name", model)
        # A VM may hide the processor's name ("Intel(R) Xeon(R) Processor"); family and model
        # still tell one generation from another (under that name the growth probe's reference
        # bed took 40.1 ns per disk on 2026-12-12 and 18.4 on a machine of model 167 on 2026-12-17).
        if "cpu family" in fields and "model" in fields:
            model += f" (family {fields['cpu family']}, model {fields['model']})"
    except OSError:
        pass
    return (f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"numpy {np.__version__}, numba {numba.__version__}, single thread")


def _rate(sim: Simulation, steps: int, repeats: int = 3) -> float:
    """Best steps per CPU second of `repeats` runs of `steps` steps (the state moves on between
    them). CPU time, not wall: on a shared machine the wall clock also counts waiting for a core."""
    best = 0.0
    for _ in range(repeats):
        t0 = time.process_time()
        sim.run(steps)
        best = max(best, steps / (time.process_time() - t0))
    return best


def _settled_copy(scene: Scene, bed: Simulation, events: bool = False, supports: bool = True) -> Simulation:
    sim = Simulation.from_checkpoint(scene, bed.checkpoint(), events=events, supports=supports)
    sim.run(2000)
    sim.take_events()
    return sim


TITLES = {"sim": "Simulator speed", "features": "Paying only for what a scene uses", "log": "Logging and replay",
          "taps": "Tapping experiments", "view": "Rerun recordings", "lammps": "Peer comparison: LAMMPS",
          "accuracy": "Run time against error", "growth": "Growth: 512 to 32,768 disks", "stress": "Stress tests"}
GROUPS = tuple(TITLES)


def run_benchmarks(quick: bool = False, skins=None, only=None, write: Path | None = None) -> int:
    scene = Scene()
    groups = list(only) if only else list(GROUPS)
    print(f"arches bench: reference scene ({scene.n_particles} disks, box {scene.box_width} d, dt = {scene.dt:g})")
    print(f"machine: {machine()}")
    Simulation.random(scene).run(10)  # compile (or load from cache) before timing anything
    runners = {
        "sim": lambda: bench_simulator(scene, quick, tuple(skins) if skins else DEFAULT_SKINS),
        "features": lambda: bench_features(scene, quick),
        "log": lambda: bench_logging(scene, quick),
        "taps": lambda: bench_taps(scene, quick),
        "view": lambda: bench_view(quick),
        "lammps": lambda: _bench_module("bench_lammps")(quick),
        "accuracy": lambda: _bench_module("bench_accuracy")(
            quick, figure=write.parent / "accuracy.png" if write is not None else None),
        "growth": lambda: _bench_module("bench_growth")(quick),
        "stress": lambda: _bench_module("bench_stress")(quick),
    }
    for name in groups:
        print()
        captured = io.StringIO()
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(_Tee(sys.stdout, captured)):
            runners[name]()
        minutes = (time.perf_counter() - t0) / 60
        if write is not None:
            _write_section(write, name, captured.getvalue(), quick, minutes)
            print(f"(section {name!r} of {write} written)")
    return 0


def _bench_module(name: str):
    import importlib

    return getattr(importlib.import_module(f"pipeline.{name}"), name)


class _Tee(io.TextIOBase):
    def __init__(self, *streams):
        self.streams = streams

    def write(self, text: str) -> int:
        for stream in self.streams:
            stream.write(text)
        return len(text)

    def flush(self) -> None:
        for stream in self.streams:
            stream.flush()


HEADER = """# Benchmarks

Every figure here is printed by `arches bench` (`make bench` runs all groups); each section is
replaced by `arches bench --only GROUP --write docs/benchmarks.md`, and says when and where it
ran. Rates on a shared VM move by 10-30% between runs: compare figures of one section (measured
side by side in one run), not across sections.
"""


def _write_section(path: Path, name: str, text: str, quick: bool, minutes: float) -> None:
    """Replace (or append) the section of one group in the Markdown file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    old = path.read_text() if path.exists() else HEADER
    stamp = (f"<!-- bench:{name} -->\n## {TITLES[name]}\n\n`arches bench --only {name}{' --quick' if quick else ''}`, "
             f"{datetime.date.today().isoformat()}, {minutes:.1f} min; {machine()}.\n\n")
    body = re.sub(r"^#{2,3} .*\n\n?", "", text.strip() + "\n", count=1)  # the group's own heading
    section = stamp + body + f"<!-- /bench:{name} -->\n"
    pattern = re.compile(rf"<!-- bench:{name} -->.*?<!-- /bench:{name} -->\n", re.S)
    new = pattern.sub(lambda _: section, old) if pattern.search(old) else old.rstrip("\n") + "\n\n" + section
    path.write_text(new)


def bench_simulator(scene: Scene, quick: bool, skins) -> None:
    steps = 5000 if quick else 20000
    n = scene.n_particles
    bed = Simulation.random(scene)
    report = deposit(bed)
    print(f"deposit from the random start: {report.sim_time:.1f} sqrt(d/g) simulated, "
          f"{report.steps} steps in {report.wall_seconds:.1f} s ({report.steps_per_second:,.0f} steps/s), "
          f"{'at rest' if report.at_rest else 'NOT at rest'}, phi = {report.phi:.4f}, z = {report.z:.3f}")

    print()
    print("| skin (d) | falling steps/s | falling particle-steps/s | dense steps/s | dense particle-steps/s |")
    print("|---|---|---|---|---|")
    rows = {skin: (Simulation.random(scene.replace(skin=skin)), _settled_copy(scene.replace(skin=skin), bed))
            for skin in skins}
    best = {skin: [0.0, 0.0] for skin in skins}
    # Each falling bed is timed once per round, so round k of every skin covers the same part
    # of the fall; the rounds interleave all skins so that drifts of the machine hit all alike.
    for _ in range(3):
        for skin, (falling, dense) in rows.items():
            best[skin][0] = max(best[skin][0], _rate(falling, steps, 1))
            best[skin][1] = max(best[skin][1], _rate(dense, steps, 1))
    for skin, (falling, dense) in best.items():
        label = f"{skin:g}" + (" (cell list every step)" if skin < 1e-3 else "")
        print(f"| {label} | {falling:,.0f} | {falling * n:,.3g} | {dense:,.0f} | {dense * n:,.3g} |", flush=True)

    print()
    variants = {"no supports, no events": (False, False), "supports": (True, False),
                "supports and events": (True, True)}
    sims = {name: _settled_copy(scene, bed, events=ev, supports=sup) for name, (sup, ev) in variants.items()}
    rates = {name: 0.0 for name in sims}
    for _ in range(3):  # interleaved, best of three: drifts of the machine hit every variant alike
        for name, s in sims.items():
            rates[name] = max(rates[name], _rate(s, steps, 1))
            s.take_events()
    base = rates["no supports, no events"]
    print(f"dense bed, skin {scene.skin} d, best of 3 interleaved runs of {steps} steps, in CPU time:")
    print()
    for name, rate in rates.items():
        print(f"- {name}: {rate:,.0f} steps/s ({rate / base:.3f} of the plain run)")


# The features' differences are a few percent: more rounds than elsewhere steady the best of them.
# Paired chunks, as in bench_compare: each round runs every variant for one chunk, in an order
# that rotates from round to round, and a variant's figure is the median over rounds of its
# speed against "everything" in the same round, so that the machine's slow spells, which swing
# best-of-N timings by tens of percent on this VM, hit both sides of each ratio alike.
ROUNDS_FEATURES, QUICK_ROUNDS_FEATURES = 60, 5
CHUNK_FEATURES = 1000


def bench_features(scene: Scene, quick: bool) -> None:
    """Speed of the dense bed with each feature on and off, against everything on, in paired chunks.

    Off is the kernel variant compiled without the feature (sim.step.kernel_for): the code is
    not there, so "off" is the build without it by construction. For friction the same scene
    (mu = 0) also runs through the variant with friction compiled in, which shows what a
    run-time branch would have cost. The box motion stays a run-time branch, evaluated once
    per step: a tap of amplitude 0 runs that code path on the same bed. A second copy of
    "everything" gives the harness's own spread.
    """
    from sim import step as kernel

    rounds = QUICK_ROUNDS_FEATURES if quick else ROUNDS_FEATURES
    bed = Simulation.random(scene)
    deposit(bed)
    everything = kernel.Features(events=True)

    def variant(features, **changes):
        s = Simulation.from_checkpoint(scene.replace(**changes), bed.checkpoint(),
                                       supports=features.supports, events=features.events)
        s._features = lambda: features  # the benchmark picks the variant, not the scene
        s.run(10)
        s.take_events()
        return s

    def without(**off):
        return dataclasses.replace(everything, **off)

    moving = variant(everything)
    moving.set_box_motion(SineTap(amplitude=0.0, t_start=moving.time, omega=1e-9))  # moving, at y = 0
    base, copy = "everything (friction, rotation, supports, events)", "everything, a second copy (the harness's own spread)"
    sims = {
        base: variant(everything),
        copy: variant(everything),
        "no events": variant(without(events=False)),
        "no supports, no events": variant(without(supports=False, events=False)),
        "no rotation": variant(without(rotation=False), rotation=False),
        "no friction (mu = 0)": variant(without(friction=False), mu=0.0),
        "mu = 0 through the friction variant": variant(everything, mu=0.0),
        "moving-box code path (a tap of amplitude 0)": moving,
        "nothing (no friction, rotation, supports, events)":
            variant(kernel.Features(friction=False, rotation=False, supports=False, events=False),
                    mu=0.0, rotation=False),
    }
    names = list(sims)
    seconds = {name: [] for name in names}
    for r in range(rounds):
        for name in names[r % len(names):] + names[:r % len(names)]:
            t0 = time.process_time()
            sims[name].run(CHUNK_FEATURES)
            seconds[name].append(time.process_time() - t0)
            sims[name].take_events()
    speed = {name: sorted(b / t for b, t in zip(seconds[base], seconds[name])) for name in names}

    def median(values):
        return float(np.median(values))

    print(f"Dense settled bed ({scene.n_particles} disks), {rounds} rounds of {CHUNK_FEATURES} steps per row, "
          "in CPU time; each round runs every row once, in an order that turns by one row per round. "
          "Speed against everything: the median over rounds of (everything's seconds / the row's) in the "
          "same round; the middle half of those ratios beside it. Each row is its own compiled kernel "
          "variant unless it says otherwise.")
    print()
    print("| variant | us per step (median) | speed against everything | middle half of the rounds |")
    print("|---|---|---|---|")
    for name in names:
        q = speed[name]
        print(f"| {name} | {median(seconds[name]) / CHUNK_FEATURES * 1e6:.2f} | {median(q) - 1:+.1%} | "
              f"{q[len(q) // 4] - 1:+.1%} .. {q[(3 * len(q)) // 4] - 1:+.1%} |")
    branch = median([a / b for a, b in zip(seconds["no friction (mu = 0)"], seconds["mu = 0 through the friction variant"])])
    print()
    print(f"A frictionless scene through the variant with friction compiled in runs at {branch:.3f} of the "
          f"speed of the variant without it (median of paired rounds): that difference is what a run-time "
          f"branch would cost; arches picks the variant without it (Simulation._features). The moving-box "
          f"path runs at {median(speed['moving-box code path (a tap of amplitude 0)']):.3f} of the speed at "
          f"rest, against {median(speed[copy]):.3f} "
          f"for a second copy of the same.")
    _bench_frames(scene, quick)


def _bench_frames(scene: Scene, quick: bool) -> None:
    """Logging a deposit with and without frames every 1000 steps (same seed, paired rounds, CPU
    time: in wall time, with two rounds, the run of 2026-12-17 had frames 16% faster; best of 5
    gave +2.0% and +10.8% in two runs of 2026-12-18)."""
    import tempfile

    from pipeline.protocols import Protocol
    from pipeline.record import record_bed

    small = scene.replace(n_particles=128, fill_height=40.0)
    seconds = {0: [], 1000: []}
    size = {}
    with tempfile.TemporaryDirectory() as tmp:
        rounds = 1 if quick else 9
        for r in range(rounds):
            for every in (0, 1000) if r % 2 == 0 else (1000, 0):
                log = Path(tmp) / f"frames-{every}" / "bed.mcap"
                log.parent.mkdir(exist_ok=True)
                log.unlink(missing_ok=True)
                t0 = time.process_time()
                record_bed(small, log, protocol=Protocol(kind="deposit", constant_gammas=(), frames_every=every))
                seconds[every].append(time.process_time() - t0)
                size[every] = log.stat().st_size / 1024
    plain, framed = float(np.median(seconds[0])), float(np.median(seconds[1000]))
    ratios = sorted(f / p for f, p in zip(seconds[1000], seconds[0]))
    print()
    print(f"Frames (CPU time, {rounds} rounds, each logging both in turns that alternate): logging the deposit "
          f"of a {small.n_particles}-disk bed without frames took {plain:.2f} s (median; {size[0]:,.0f} KiB), "
          f"with a frame every 1000 steps {framed:.2f} s ({size[1000]:,.0f} KiB): "
          f"{float(np.median(ratios)) - 1:+.1%} (median of the paired rounds; middle half "
          f"{ratios[len(ratios) // 4] - 1:+.1%} .. {ratios[(3 * len(ratios)) // 4] - 1:+.1%}).")


def bench_logging(scene: Scene, quick: bool) -> None:
    """A deposit and a tap at Gamma = 1, logged (every topic) and not, same seed; then replay."""
    import tempfile
    from pathlib import Path

    from pipeline.protocols import Protocol
    from pipeline.record import record_bed
    from pipeline.replay import replay_log

    gammas = (1.0,)
    max_steps = Protocol().max_tap_steps
    rounds = 1 if quick else 3
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "bed.mcap"
        plain_s, logged_s = [], []
        for _ in range(rounds):  # interleaved; the minimum is the least disturbed run
            t0 = time.perf_counter()
            s = Simulation.random(scene)
            for gamma in (0.0,) + gammas:
                if gamma:
                    s.set_box_motion(SineTap.from_gamma(gamma, t_start=s.time))
                s.run_until_settled(max_steps)
                s.set_box_motion(None)
            plain_s.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            saved = record_bed(scene, log, gammas=gammas)
            logged_s.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        result = replay_log(log)
        replay = time.perf_counter() - t0
        size = log.stat().st_size
        from pipeline.tables import recording_tables

        t0 = time.perf_counter()
        recording_tables(log, static=False)
        tables_dynamic = time.perf_counter() - t0
        t0 = time.perf_counter()
        recording_tables(log, static=True)
        tables_static = time.perf_counter() - t0
    assert result.ok, "replay of the benchmark log failed its digests"
    steps = sum(t.settle_steps for t in saved)
    plain, logged = min(plain_s), min(logged_s)
    print(f"logging: deposit + 1 tap at Gamma 1 ({steps:,} steps), {rounds} interleaved rounds:")
    print()
    print(f"- unlogged {plain:.2f} s (runs: {', '.join(f'{t:.2f}' for t in plain_s)})")
    print(f"- logged   {logged:.2f} s (runs: {', '.join(f'{t:.2f}' for t in logged_s)}), every topic on")
    ratios = sorted(b / a for a, b in zip(plain_s, logged_s))
    # Each round runs both back to back, so the machine's slow spells hit a pair alike: the
    # median of the paired ratios is the robust figure, fastest against fastest the optimistic one.
    print(f"- overhead of logging: median of the paired rounds {100 * (ratios[len(ratios) // 2] - 1):+.1f}%, "
          f"fastest against fastest {100 * (logged / plain - 1):+.1f}%")
    deposit, tap = result.taps
    print(f"- events: deposit {deposit.events:,}, tap {tap.events:,}; log {size / 1024:,.0f} KiB: deposit "
          f"{saved[0].log_offset / 1024:,.0f} KiB, tap {(saved[1].log_offset - saved[0].log_offset) / 1024:,.0f} KiB")
    rate = result.events / replay
    print(f"- replay: {rate:,.0f} events/s; the tap replays in {tap.events / rate:.3f} s against "
          f"{saved[1].wall_seconds:.2f} s to simulate and log it ({saved[1].wall_seconds * rate / tap.events:,.0f}x)")
    n_conf = len(result.taps)
    print(f"- replay to tables: {n_conf / tables_dynamic:.1f} saved configurations/s without the static criteria, "
          f"{n_conf / tables_static:.1f} with them")


def bench_taps(scene: Scene, quick: bool) -> None:
    """Annealing ramps on two beds, the reference scene and the `fast` preset's, each with one and
    with two workers; the seconds per tap project each preset's wall time (pipeline/projection.py)."""
    import tempfile

    from pipeline.experiment import run_experiment
    from pipeline.projection import TapCost, critical_path, project
    from pipeline.protocols import Experiment, Protocol, annealing_schedule, load_preset
    from pipeline.tables import recording_tables

    protocol = Protocol(kind="annealing", beds=2, delta_gamma=1.5 if quick else 0.5,
                        gamma_max=4.5 if quick else 6.0, cycles=1, constant_gammas=())
    fast = load_preset("fast")
    fast_protocol = dataclasses.replace(protocol, settle_steps=fast.protocol.settle_steps)
    runs = {("paper", 1): (scene, protocol), ("paper", 2): (scene, protocol),
            ("fast", 1): (fast.scene, fast_protocol), ("fast", 2): (fast.scene, fast_protocol)}
    bed = Simulation.random(scene)
    deposit(bed)
    probe = _settled_copy(scene, bed, events=True)
    speeds = [_speed(probe)]
    walls, saved = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for (preset, workers), (run_scene, run_protocol) in runs.items():
            folder = Path(tmp) / f"{preset}-w{workers}"
            t0 = time.perf_counter()
            outcomes = run_experiment(Experiment(run_scene, run_protocol, "bench"), folder, workers=workers,
                                      report=lambda line: None)
            walls[preset, workers] = time.perf_counter() - t0
            saved[preset, workers] = [entry for o in outcomes for entry in o.saved]
            speeds.append(_speed(probe))
        table_rates = []
        for static in (False, True):
            t0 = time.perf_counter()
            tables = recording_tables(Path(tmp) / "paper-w1", static=static)
            table_rates.append(len(tables["taps"]) / (time.perf_counter() - t0))
    n_saved = len(saved["paper", 1])
    print(f"Two beds, deposit + ramp up to Gamma {protocol.gamma_max} and down in steps of "
          f"{protocol.delta_gamma} ({n_saved} saved configurations per run); `fast` is the scene of "
          f"that preset (dt = {fast.scene.dt:g}, settle criterion {fast.protocol.settle_steps} steps, the "
          f"paper's 10^4 steps of 1e-4 in time).")
    print()
    for (preset, workers), wall in walls.items():
        print(f"- {preset} scene, {workers} worker(s): {wall:.0f} s, "
              f"{len(saved[preset, workers]) / wall * 3600:,.0f} saved configurations per hour")
    for preset in ("paper", "fast"):
        print(f"- two workers against one ({preset} scene): {walls[preset, 1] / walls[preset, 2]:.2f}x")
    print(f"- replay to tables of this annealing recording: {table_rates[0]:.1f} saved configurations/s, "
          f"{table_rates[1]:.1f} with the static criteria")
    print(f"- the machine's speed through the group: the dense bed (512 disks, supports and events) alone, "
          f"in wall us per step, before the first run, after each run: {', '.join(f'{v:.1f}' for v in speeds)} "
          f"(the seconds below scale with it)")
    print()
    print("| Gamma | phase | steps per tap, paper | s per tap, paper, 1 worker | s per tap, paper, 2 workers "
          "| steps per tap, fast | s per tap, fast, 1 worker | s per tap, fast, 2 workers |")
    print("|---|---|---|---|---|---|---|---|")
    cells = {key: _per_gamma(entries) for key, entries in saved.items()}
    for key in sorted(cells["paper", 1], key=lambda k: (k[1] != "up", k[0])):
        row = []
        for preset in ("paper", "fast"):
            one, two = cells[preset, 1].get(key), cells[preset, 2].get(key)
            row += [f"{one[0]:,.0f}" if one else "-", f"{one[1]:.2f}" if one else "-", f"{two[1]:.2f}" if two else "-"]
        print(f"| {key[0]:g} | {key[1]} | " + " | ".join(row) + " |")
    print()
    costs = {key: TapCost.of(entries) for key, entries in saved.items()}
    for preset, measured in (("paper", "paper"), ("fast", "fast"), ("figures", "paper")):
        p = load_preset(preset).protocol
        alone_cost, shared_cost = costs[measured, 1], costs[measured, 2]
        projected, bound = project(p, alone_cost, shared_cost), project(p, shared_cost, shared_cost)
        print(f"- projected `{preset}` preset ({p.beds} bed(s) x ({len(annealing_schedule(p)) - 1} ramp taps + "
              f"{len(p.constant_gammas)} x {p.constant_taps} constant taps)): {projected.wall / 3600:.2f} h on two "
              f"workers, {projected.alone / 3600:.2f} h of it with a single bed running (pipeline/projection.py; "
              f"{bound.wall / 3600:.2f} h with every tap at the two-worker price); "
              f"{projected.serial / 3600:.2f} h on one worker")
    p = load_preset("paper").protocol
    steps = critical_path(p, TapCost.of(saved["paper", 1], "settle_steps"))
    seconds = critical_path(p, costs["paper", 1])
    print(f"- the `paper` preset's longest chain of taps that must run one after another (the ramp, up "
          f"and back down to the tap a constant run starts from, then that run): {steps / 1e6:.0f} M steps, {seconds / 3600:.2f} h "
          f"at the one-worker seconds ({1e6 * seconds / steps:.1f} us per step), which no schedule on any "
          f"number of workers beats; 1 h needs {3600e6 / steps:.1f} us per step along it")


# Steps of one reading of the machine's speed: about 0.1-0.2 s, so that a slow spell shows.
SPEED_STEPS = 5000


def _speed(bed: Simulation) -> float:
    """Wall us per step of bed over SPEED_STEPS steps: the machine's speed at this moment (wall,
    like the taps' seconds, so that it shows the spells when the VM gets less of a core)."""
    t0 = time.perf_counter()
    bed.run(SPEED_STEPS)
    bed.take_events()
    return (time.perf_counter() - t0) / SPEED_STEPS * 1e6


def _per_gamma(entries) -> dict:
    """(Gamma, phase) -> (mean steps per tap, mean seconds per tap), taps only."""
    rows = {}
    for e in entries:
        if e.phase != "deposit":
            rows.setdefault((round(e.gamma, 4), e.phase), []).append(e)
    return {k: (float(np.mean([e.settle_steps for e in v])), float(np.mean([e.wall_seconds for e in v])))
            for k, v in rows.items()}


def bench_view(quick: bool) -> None:
    """Seconds to convert long logs to .rrd, and .rrd bytes per tap (64-disk beds, Gamma 1)."""
    import tempfile
    from pathlib import Path

    from pipeline.record import record_bed
    from pipeline.rerun_view import write_rrd

    scene = Scene(n_particles=64, box_width=8.0, fill_height=20.0)
    sizes = (20,) if quick else (100, 1000)
    print("view: .rrd from logs of a 64-disk bed tapped at Gamma 1 (recording them is not timed)")
    print()
    with tempfile.TemporaryDirectory() as tmp:
        for taps in sizes:
            log = Path(tmp) / f"taps-{taps}" / "bed-000.mcap"
            log.parent.mkdir()
            record_bed(scene, log, gammas=(1.0,) * taps)
            t0 = time.perf_counter()
            info = write_rrd(log, log.with_suffix(".rrd"))
            wall = time.perf_counter() - t0
            size = info["path"].stat().st_size
            print(f"- {taps + 1} saved configurations: {wall:.2f} s to convert, "
                  f"{size / 1024:,.0f} KiB ({size / (taps + 1) / 1024:.1f} KiB per configuration)", flush=True)
