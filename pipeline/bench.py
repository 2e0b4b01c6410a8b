"""Benchmarks on the reference scene (`arches bench`, `make bench`), in groups:

- sim: the Verlet skin's cost over a deposit and two taps, every skin on the same trajectory
  in paired chunks (a skin near zero is a cell list every step);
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


# The skin's figures come from the work a run does, not from a frozen bed: the deposit from
# the random start and one tap at each of these Gammas (the ramp's middle and the strong end,
# where a tap takes the most steps), in chunks of this many steps.
SKIN_TAP_GAMMAS = (2.0, 5.0)
CHUNK_SKINS = 2000
QUICK_STEPS_SKINS = 20_000  # --quick: each workload stops here


def bench_simulator(scene: Scene, quick: bool, skins) -> None:
    """The Verlet skin's cost, in paired chunks: every skin gives the same trajectory bit for
    bit (sim/neighbours.py), so chunk k is the same work for every skin and only the list's
    upkeep differs; the skins run it in turns, as the features do (_paired_rounds)."""
    ref = scene.skin if scene.skin in skins else skins[0]
    limit = QUICK_STEPS_SKINS if quick else None

    def sink(_batch):  # events on, as in a recording; their rows are not needed here
        pass

    def run_chunk(s):
        return s.run_until_settled(CHUNK_SKINS)

    def until_settled(rounds, last):  # every skin settles at the same step, so the last one run tells
        return not (rounds and last.settled) and (limit is None or rounds * CHUNK_SKINS < limit)

    def workload(name, sims):
        start = sims[ref].step
        seconds, last = _paired_rounds(sims, run_chunk, until_settled)
        same = all(np.array_equal(s.positions, sims[ref].positions) for s in sims.values())
        print(f"- {name}: {sims[ref].step - start:,} steps, "
              f"{'settled' if last[ref].settled else 'stopped before settling'}; every skin ends "
              f"{'bitwise at the same positions' if same else 'at DIFFERENT positions'}", flush=True)
        workloads[name] = (sims, seconds, sims[ref].step - start)

    print(f"Reference scene, supports and events on; every workload runs each skin in chunks of {CHUNK_SKINS} "
          "steps, in turns whose order rotates by one skin per round, in CPU time. Speed against skin "
          f"{ref:g}: the median over rounds of (skin {ref:g}'s seconds / the skin's) in the same round; the "
          "middle half of those ratios in brackets. Rebuilds: Verlet-list builds per 1000 steps.")
    print()
    workloads = {}
    workload("deposit from the random start",
             {skin: Simulation.random(scene.replace(skin=skin), event_sink=sink) for skin in skins})
    bed = workloads["deposit from the random start"][0][ref].checkpoint()
    for gamma in SKIN_TAP_GAMMAS:
        sims = {skin: Simulation.from_checkpoint(scene.replace(skin=skin), bed, event_sink=sink) for skin in skins}
        for s in sims.values():
            s.set_box_motion(SineTap.from_gamma(gamma, t_start=s.time))
        workload(f"a tap at Gamma {gamma:g} of the deposited bed", sims)
    print()
    names = list(workloads)
    print("| skin (d) | " + " | ".join(f"{name}: us per step, speed against {ref:g}" for name in names)
          + " | rebuilds per 1000 steps |")
    print("|---|" + "---|" * len(names) + "---|")
    for skin in skins:
        cells, rebuilds = [], []
        for name in names:
            sims, seconds, steps = workloads[name]
            q = _ratios(seconds, ref)[skin]
            cells.append(f"{sum(seconds[skin]) / steps * 1e6:.2f}, {_median(q):.3f} ({_middle_half(q, '.3f')})")
            rebuilds.append(f"{1000 * sims[skin].n_rebuilds / steps:.1f}")
        label = f"{skin:g}" + (" (cell list every step)" if skin < 1e-3 else "")
        print(f"| {label} | " + " | ".join(cells) + f" | {', '.join(rebuilds)} |", flush=True)
    print()
    print("The cost of supports and events, of friction and rotation: see the features group.")


def _paired_rounds(sims: dict, run_chunk, more) -> tuple[dict, dict]:
    """CPU seconds of each simulation's chunks, and each one's last chunk's result: every round
    runs each once, in an order that turns by one per round, while more(rounds done, the first
    simulation's last result) holds. Paired chunks let the machine's slow spells, which swing
    best-of-N timings by tens of percent on this VM, hit both sides of each ratio alike."""
    names = list(sims)
    seconds = {name: [] for name in names}
    last = {}
    rounds = 0
    while more(rounds, last.get(names[0])):
        for name in names[rounds % len(names):] + names[:rounds % len(names)]:
            t0 = time.process_time()
            last[name] = run_chunk(sims[name])
            seconds[name].append(time.process_time() - t0)
        rounds += 1
    return seconds, last


def _ratios(seconds: dict, base) -> dict:
    """Per name, the sorted ratios (base's seconds / its seconds) of the paired rounds."""
    return {name: sorted(b / t for b, t in zip(seconds[base], seconds[name])) for name in seconds}


def _median(values) -> float:
    return float(np.median(values))


def _middle_half(q: list, fmt: str) -> str:
    return f"{q[len(q) // 4]:{fmt}} .. {q[(3 * len(q)) // 4]:{fmt}}"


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
        state = bed.checkpoint()
        if changes.get("rotation") is False:  # a scene without rotation holds every spin at zero
            state["spins"] = np.zeros_like(state["spins"])
        s = Simulation.from_checkpoint(scene.replace(**changes), state,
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

    def run_chunk(s):
        s.run(CHUNK_FEATURES)
        s.take_events()

    seconds, _ = _paired_rounds(sims, run_chunk, lambda done, _last: done < rounds)
    speed = _ratios(seconds, base)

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
        print(f"| {name} | {_median(seconds[name]) / CHUNK_FEATURES * 1e6:.2f} | {_median(q) - 1:+.1%} | "
              f"{_middle_half([x - 1 for x in q], '+.1%')} |")
    branch = _median([a / b for a, b in zip(seconds["no friction (mu = 0)"], seconds["mu = 0 through the friction variant"])])
    print()
    print(f"A frictionless scene through the variant with friction compiled in runs at {branch:.3f} of the "
          f"speed of the variant without it (median of paired rounds): that difference is what a run-time "
          f"branch would cost; arches picks the variant without it (Simulation._features). The moving-box "
          f"path runs at {_median(speed['moving-box code path (a tap of amplitude 0)']):.3f} of the speed at "
          f"rest, against {_median(speed[copy]):.3f} "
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
    size = {}
    rounds = 1 if quick else 9
    with tempfile.TemporaryDirectory() as tmp:
        def log_deposit(every):
            log = Path(tmp) / f"frames-{every}" / "bed.mcap"
            log.parent.mkdir(exist_ok=True)
            log.unlink(missing_ok=True)
            record_bed(small, log, protocol=Protocol(kind="deposit", constant_gammas=(), frames_every=every))
            size[every] = log.stat().st_size / 1024

        seconds, _ = _paired_rounds({0: 0, 1000: 1000}, log_deposit, lambda done, _last: done < rounds)
    plain, framed = _median(seconds[0]), _median(seconds[1000])
    ratios = _ratios(seconds, 1000)[0]  # with frames against without
    print()
    print(f"Frames (CPU time, {rounds} rounds, each logging both, in turns that alternate): logging the deposit "
          f"of a {small.n_particles}-disk bed without frames took {plain:.2f} s (median; {size[0]:,.0f} KiB), "
          f"with a frame every 1000 steps {framed:.2f} s ({size[1000]:,.0f} KiB): "
          f"{_median(ratios) - 1:+.1%} (median of the paired rounds; middle half "
          f"{_middle_half([x - 1 for x in ratios], '+.1%')}).")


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
