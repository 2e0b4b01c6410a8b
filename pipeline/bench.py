"""Benchmarks on the reference scene, single thread (`arches bench`, `make bench`).

Simulator: steps/s and particle-steps/s in the falling phase and in the dense settled bed, the
time to settle a deposit from the random start, the cost of support tracking and of contact
events, and all of it for several Verlet skins (a skin near zero is a cell list every step).
Logs: the cost of recording every topic against the same run unlogged, events and bytes per
tap, and replay speed against simulation speed. Taps: taps per hour with one and two workers,
steps per tap against Gamma, and the projected wall time of the `paper` preset.
"""
from __future__ import annotations

import os
import platform
import time

import numba
import numpy as np

from pipeline.deposit import deposit
from sim import Scene, Simulation, SineTap

DEFAULT_SKINS = (1e-6, 0.1, 0.2, 0.3, 0.5)  # a skin near zero: a cell list every step


def machine() -> str:
    model = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            model = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return (f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"numpy {np.__version__}, numba {numba.__version__}, single thread")


def _rate(sim: Simulation, steps: int, repeats: int = 3) -> float:
    """Best steps/s of `repeats` runs of `steps` steps (the state moves on between them)."""
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.run(steps)
        best = max(best, steps / (time.perf_counter() - t0))
    return best


def _settled_copy(scene: Scene, bed: Simulation, events: bool = False, supports: bool = True) -> Simulation:
    sim = Simulation.from_checkpoint(scene, bed.checkpoint(), events=events, supports=supports)
    sim.run(2000)
    sim.take_events()
    return sim


def run_benchmarks(quick: bool = False, skins=None, only: str | None = None) -> int:
    scene = Scene()
    print(f"arches bench: reference scene ({scene.n_particles} disks, box {scene.box_width} d, dt = {scene.dt:g})")
    print(f"machine: {machine()}")
    Simulation.random(scene).run(10)  # compile (or load from cache) before timing anything
    if only in (None, "sim"):
        bench_simulator(scene, quick, tuple(skins) if skins else DEFAULT_SKINS)
    if only in (None, "log"):
        print()
        bench_logging(scene, quick)
    if only in (None, "taps"):
        print()
        bench_taps(scene, quick)
    if only in (None, "view"):
        print()
        bench_view(quick)
    return 0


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
    print(f"dense bed, skin {scene.skin} d, best of 3 interleaved runs of {steps} steps:")
    for name, rate in rates.items():
        print(f"  {name:24s} {rate:9,.0f} steps/s  ({rate / base:.3f} of the plain run)")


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
    print(f"  unlogged {plain:.2f} s (runs: {', '.join(f'{t:.2f}' for t in plain_s)})")
    print(f"  logged   {logged:.2f} s (runs: {', '.join(f'{t:.2f}' for t in logged_s)}), every topic on")
    ratios = sorted(b / a for a, b in zip(plain_s, logged_s))
    # Each round runs both back to back, so the machine's slow spells hit a pair alike: the
    # median of the paired ratios is the robust figure, fastest against fastest the optimistic one.
    print(f"  overhead of logging: median of the paired rounds {100 * (ratios[len(ratios) // 2] - 1):+.1f}%, "
          f"fastest against fastest {100 * (logged / plain - 1):+.1f}%")
    deposit, tap = result.taps
    print(f"  events: deposit {deposit.events:,}, tap {tap.events:,}; log {size / 1024:,.0f} KiB: deposit "
          f"{saved[0].log_offset / 1024:,.0f} KiB, tap {(saved[1].log_offset - saved[0].log_offset) / 1024:,.0f} KiB")
    rate = result.events / replay
    print(f"  replay: {rate:,.0f} events/s; the tap replays in {tap.events / rate:.3f} s against "
          f"{saved[1].wall_seconds:.2f} s to simulate and log it ({saved[1].wall_seconds * rate / tap.events:,.0f}x)")
    n_conf = len(result.taps)
    print(f"  replay to tables: {n_conf / tables_dynamic:.1f} saved configurations/s without the static criteria, "
          f"{n_conf / tables_static:.1f} with them")


def bench_taps(scene: Scene, quick: bool) -> None:
    """Annealing ramps of the reference scene on two beds, with one and with two workers."""
    import tempfile
    from pathlib import Path

    import numpy as np

    from pipeline.experiment import run_experiment
    from pipeline.protocols import Experiment, Protocol, annealing_schedule, branch_tap, load_preset

    protocol = Protocol(kind="annealing", beds=2, delta_gamma=1.5 if quick else 0.5,
                        gamma_max=4.5 if quick else 6.0, cycles=1, constant_gammas=())
    experiment = Experiment(scene, protocol, "bench")
    walls, outcomes = {}, {}
    from pipeline.tables import recording_tables

    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            t0 = time.perf_counter()
            outcomes[workers] = run_experiment(experiment, Path(tmp) / f"w{workers}", workers=workers,
                                               report=lambda line: None)
            walls[workers] = time.perf_counter() - t0
        table_rates = []
        for static in (False, True):
            t0 = time.perf_counter()
            tables = recording_tables(Path(tmp) / "w1", static=static)
            table_rates.append(len(tables["taps"]) / (time.perf_counter() - t0))
    saved = [entry for o in outcomes[1] for entry in o.saved]
    taps = [e for e in saved if e.phase != "deposit"]
    n_saved = len(saved)
    print(f"taps: reference scene, 2 beds, deposit + ramp up to Gamma {protocol.gamma_max} and down "
          f"in steps of {protocol.delta_gamma} ({n_saved} saved configurations)")
    for workers, wall in walls.items():
        print(f"  {workers} worker(s): {wall:.0f} s, {n_saved / wall * 3600:,.0f} saved configurations per hour")
    print(f"  two workers against one: {walls[1] / walls[2]:.2f}x")
    print(f"  replay to tables of this annealing recording: {table_rates[0]:.1f} saved configurations/s, "
          f"{table_rates[1]:.1f} with the static criteria")
    print("  | Gamma | phase | mean steps per tap | mean seconds per tap (1 worker) |")
    print("  |---|---|---|---|")
    rows = {}
    for e in taps:
        rows.setdefault((round(e.gamma, 4), e.phase), []).append(e)
    for (gamma, phase), entries in sorted(rows.items(), key=lambda kv: (kv[0][1] != "up", kv[0][0])):
        print(f"  | {gamma:g} | {phase} | {np.mean([e.settle_steps for e in entries]):,.0f} | "
              f"{np.mean([e.wall_seconds for e in entries]):.2f} |")
    # Projection: seconds per tap interpolated in Gamma; one annealing bed and its two
    # constant runs on two workers, each constant run starting when the ramp reaches it.
    gammas = np.array(sorted({e.gamma for e in taps}))
    seconds = np.array([np.mean([e.wall_seconds for e in taps if e.gamma == g]) for g in gammas])
    deposit = np.mean([e.wall_seconds for e in saved if e.phase == "deposit"])
    paper = load_preset("paper").protocol
    schedule = annealing_schedule(paper)
    per_tap = np.interp([t.gamma for t in schedule[1:]], gammas, seconds)
    ends = deposit + np.concatenate([[0.0], np.cumsum(per_tap)])  # time at which tap k is saved
    anneal = ends[-1]
    free = [anneal, 0.0]  # worker 0 runs the ramp; worker 1 is free
    finish = anneal
    for gamma in sorted(paper.constant_gammas, key=lambda g: branch_tap(paper, g).tap):
        start = ends[branch_tap(paper, gamma).tap]
        length = paper.constant_taps * float(np.interp(gamma, gammas, seconds))
        w = int(np.argmin(free))
        begin = max(start, free[w])
        free[w] = begin + length
        finish = max(finish, free[w])
    one_worker = anneal + sum(paper.constant_taps * float(np.interp(g, gammas, seconds)) for g in paper.constant_gammas)
    print(f"  projected `paper` preset ({len(schedule) - 1} ramp taps + {len(paper.constant_gammas)} x "
          f"{paper.constant_taps} constant taps): {one_worker / 3600:.2f} h on one worker, "
          f"{finish / 3600:.2f} h on two")


def bench_view(quick: bool) -> None:
    """Seconds to convert long logs to .rrd, and .rrd bytes per tap (64-disk beds, Gamma 1)."""
    import tempfile
    from pathlib import Path

    from pipeline.record import record_bed
    from pipeline.rerun_view import write_rrd

    scene = Scene(n_particles=64, box_width=8.0, fill_height=20.0)
    sizes = (20,) if quick else (100, 1000)
    print("view: .rrd from logs of a 64-disk bed tapped at Gamma 1 (recording them is not timed)")
    with tempfile.TemporaryDirectory() as tmp:
        for taps in sizes:
            log = Path(tmp) / f"taps-{taps}" / "bed-000.mcap"
            log.parent.mkdir()
            record_bed(scene, log, gammas=(1.0,) * taps)
            t0 = time.perf_counter()
            info = write_rrd(log, log.with_suffix(".rrd"))
            wall = time.perf_counter() - t0
            size = info["path"].stat().st_size
            print(f"  {taps + 1} saved configurations: {wall:.2f} s to convert, "
                  f"{size / 1024:,.0f} KiB ({size / (taps + 1) / 1024:.1f} KiB per configuration)", flush=True)
