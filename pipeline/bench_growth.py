"""Growth benchmark: cost per particle-step and peak memory from 512 to 32,768 disks.

Every per-step loop of the simulator runs over the disks or over their few neighbours, so the
cost per particle-step should stay flat and memory should grow by a fixed number of bytes per
disk as beds get bigger. This measures both on beds 1, 4, 16 and 64 times the reference scene,
wider and taller (kx copies side by side, ky on top of each other), same parameters.

- Falling phase: the first FALL_STEPS steps from the random start of that size (the fill
  fraction of the reference, 512 disks in 13.91 x 100 d). Short runs are repeated from the same
  start, so every size is timed over the same stretch of the fall, in statistically the same state.
- Dense bed: the reference bed, deposited once, copied kx times side by side and ky times on
  top of each other and relaxed until its kinetic energy first falls below the settle
  criterion's bound (a stack compacts for tens of sqrt(d/g) after it is built), its disks
  numbered copy by copy, each copy in its deposit's order (sim.placement numbers disks column
  by column, and a deposit moves them little sideways). The full run also times the same numbers of disks in beds one copy tall, and the
  largest beds with their disks in a random permutation (statistically the placement's order
  before placement sorted it) and, dense, sorted by position. The one-copy-tall control repeats
  one copy side by side; at the largest size it is also timed as bands cut from the relaxed
  stack and laid side by side, a bed one copy tall that is not a tiling, which tells whether
  the repetition itself changes the cost.
- Force-loop probe: compute_forces alone, evaluated again and again on frozen beds (nothing
  advances, so every evaluation does the same work): the reference bed; PROBE_DEPOSITS copies of
  it one after another in memory (its pattern of contacts, the memory of a large bed); as many
  other deposits of the reference scene one after another (work per disk and memory alike, a
  pattern that does not repeat); the large dense beds. It tells a cost of size from a cost of
  pattern: the processor's branch predictor learns the sequence of contact tests of a bed that
  repeats it, as a settled 512-disk bed does step after step, and cannot hold that of a large
  bed, which does not repeat within the predictor's reach. Each row is timed with both pair
  loops, the nested one that small beds run and the flat ones of large beds.
- Memory: each bed runs in its own spawned process and reports its own peak RSS (VmHWM); a
  process that only imports the simulator and runs a 512-disk bed for 10 steps is the baseline,
  so the interpreter, numpy and the compiled kernels are not counted per disk. The table's peak
  is that of the dense bed's process, which builds one Simulation. The falling bed's process
  builds one per timed run: memory a freed Simulation leaves behind is handed to the next one
  zeroed, which makes all of its reserved buffers resident, so that peak is shown apart.

Times are CPU seconds of the process that runs the bed (the machine may be shared, and wall
time counts the other processes' work too), best of interleaved rounds: each round times
every bed once, so drifts of the machine hit all sizes alike.
"""
from __future__ import annotations

import functools
import multiprocessing
import tempfile
import time
from pathlib import Path

import numpy as np

from pipeline.deposit import deposit
from sim import Scene, Simulation, max_stable_dt
from sim.jit import kernel
from sim.simulation import SETTLE_KE
from sim.step import FLAT_PAIRS_FROM, compute_forces, compute_forces_flat
from tracker.events import UNDEFINED

SIZES = ((1, 1), (2, 2), (4, 4), (8, 8))  # (copies side by side, copies stacked): 512 .. 32,768
QUICK_SIZES = SIZES[:3]
FALL_STEPS = 1000  # 0.1 sqrt(d/g) from the start: the disks are still in flight, few collide
# One timed run of any bed: ~1 s of falling; a dense step costs about 3 times more per disk.
FALL_PARTICLE_STEPS = 32_768 * FALL_STEPS
DENSE_PARTICLE_STEPS = FALL_PARTICLE_STEPS // 3
STACK_GAP = 0.01  # d between a copy and the one below it, at their closest disks
# A stacked copy's flat bottom falls onto the rough top of the copy below and the stack
# compacts for tens of sqrt(d/g). Each bed therefore relaxes at the largest dt the scene accepts
# until its kinetic energy per disk first falls below RELAXED_KE (at most RELAX_MAX_TIME), then
# RESETTLE_STEPS at the reference dt in the process that times it. A tall stack still has
# sporadic slides after that (the conditions table prints each bed's kinetic energy at the end).
RELAXED_KE = SETTLE_KE  # m g d per disk: "at rest" as the settle criterion has it (a stack in collapse: ~1)
RELAX_MAX_TIME = 60.0  # sqrt(d/g)
RESETTLE_STEPS = 2000
CHUNK = 500  # steps between draining the recorded events, so that they do not pile up
SPAWN = multiprocessing.get_context("spawn")  # a fresh interpreter: its peak RSS is its own
PROBE_DEPOSITS = 32  # distinct reference beds (the seeds after the reference's): 16 gave 97% of the cost of 47
PROBE_DISK_EVALUATIONS = 4_000_000  # per probe row and round
PROBE_ROUNDS = 5
FORCE, TORQUE = 3, 4  # positions of the force and torque arrays in compute_forces' arguments


def bench_growth(quick: bool = False) -> None:
    """Print the growth tables (quick: up to 8,192 disks, two rounds, no control beds)."""
    sizes = QUICK_SIZES if quick else SIZES
    one_tall = [] if quick else [(kx * ky, 1) for kx, ky in sizes if ky > 1]
    largest = sizes[-1]
    rounds = 2 if quick else 3
    print("### Growth: 512 to 32,768 disks")
    print()
    # Events on, as in every timed run, so that all runs use the kernel the deposit compiles.
    bed = Simulation.random(Scene(), events=True)
    deposit(bed)
    with tempfile.TemporaryDirectory() as tmp:
        dense = sorted(set(sizes) | set(one_tall), key=lambda s: -s[0] * s[1])  # largest first: balanced
        with SPAWN.Pool(2) as pool:  # preparation, not timed: both cores
            prepared = dict(zip(dense, pool.starmap(_write_dense_bed, [(tmp, bed.positions, *s) for s in dense])))
            seeds = range(Scene().seed + 1, Scene().seed + 1 + PROBE_DEPOSITS)
            others = pool.map(_deposited, seeds)
        paths = {size: path for size, (path, _) in prepared.items()}
        jobs = [{"kind": "falling", "size": size, "order": "as placed"} for size in sizes]
        jobs += [{"kind": "dense", "size": size, "path": paths[size], "order": "as placed",
                  "relaxed": prepared[size][1]} for size in dense]
        if not quick:
            # The falling start is placed in cell-column order already: only its random permutation.
            jobs += [{"kind": "falling", "size": largest, "order": "random"}]
            jobs += [{"kind": "dense", "size": largest, "path": paths[largest], "order": order}
                     for order in ("random", "by cell")]
            banded, relaxed = _write_banded_bed(tmp, paths[largest], *largest)
            jobs += [{"kind": "dense", "size": (largest[0] * largest[1], 1), "path": banded,
                      "order": "as placed", "layout": "bands", "relaxed": relaxed}]
        baseline_kib = _baseline_kib()
        results = _measure(jobs, rounds)
        probes = _probe_rows(bed.checkpoint(), others, largest, paths, None if quick else banded)
    _print_method(rounds)
    _print_growth(results, sizes, baseline_kib)
    _print_conditions(results, sizes)
    if not quick:
        _print_one_tall(results, sizes, baseline_kib)
        _print_orders(results, largest)
    _print_probe(_probe(probes), seeds)


# -- beds --

def _scene(kx: int, ky: int) -> Scene:
    """The reference scene kx times wider with kx * ky times the disks, fill fraction kept."""
    ref = Scene()
    n, width = ref.n_particles * kx * ky, ref.box_width * kx
    fraction = ref.n_particles / ((ref.box_width - ref.diameter) * (ref.fill_height - ref.diameter))
    fill_height = ref.diameter + n / (fraction * (width - ref.diameter))
    return ref.replace(n_particles=n, box_width=width, fill_height=fill_height)


def _stack_lift(bed: np.ndarray, diameter: float) -> float:
    """Smallest lift of a copy of bed that clears bed itself by STACK_GAP."""
    y = bed[:, 1]
    top, bottom = bed[y > y.max() - 3 * diameter], bed[y < y.min() + 3 * diameter]
    dx = top[:, None, 0] - bottom[None, :, 0]
    dy = top[:, None, 1] - bottom[None, :, 1]
    near = np.abs(dx) < diameter
    return float(np.max(dy[near] + np.sqrt(diameter**2 - dx[near] ** 2))) + STACK_GAP


def _tiled(bed: np.ndarray, kx: int, ky: int) -> np.ndarray:
    """ky copies of bed stacked, kx such columns side by side with every other one mirrored:
    the disks that met a side wall in one column meet their own mirror images in the next."""
    ref = Scene()
    lift = _stack_lift(bed, ref.diameter)
    column = np.concatenate([bed + [0.0, lift * r] for r in range(ky)])
    mirrored = np.c_[ref.box_width - column[:, 0], column[:, 1]]
    return np.concatenate([(mirrored if c % 2 else column) + [ref.box_width * c, 0.0] for c in range(kx)])


def _write_dense_bed(tmp: str, bed: np.ndarray, kx: int, ky: int) -> tuple[str, float]:
    """Relax the tiled bed and save its checkpoint; returns the file and the relaxation time."""
    return _relax(Path(tmp) / f"dense-{kx}x{ky}.npz", _scene(kx, ky), _tiled(bed, kx, ky))


def _write_banded_bed(tmp: str, stack: str, kx: int, ky: int) -> tuple[str, float]:
    """The relaxed kx x ky stack cut into ky bands of equal count by height, laid side by side on
    the base and relaxed: a bed one copy tall that is not a tiling of one copy."""
    positions = np.load(stack)["positions"]
    order = np.argsort(positions[:, 1], kind="stable")
    width = _scene(kx, ky).box_width
    bands = []
    for b, band in enumerate(np.array_split(order, ky)):
        xy = positions[np.sort(band)]
        bands.append(xy + [width * b, positions[:, 1].min() - xy[:, 1].min()])
    return _relax(Path(tmp) / f"banded-{kx}x{ky}.npz", _scene(kx * ky, 1), np.concatenate(bands))


def _relax(path: Path, scene: Scene, positions: np.ndarray) -> tuple[str, float]:
    fast = scene.replace(dt=max_stable_dt(scene))  # preparation only; every timed run uses scene.dt
    sim = Simulation(fast, positions, events=True)
    while sim.time < RELAX_MAX_TIME:
        sim.run(CHUNK)
        sim.take_events()
        if sim.kinetic_energy() < RELAXED_KE * scene.n_particles:
            break
    np.savez(path, **sim.checkpoint())
    return str(path), sim.time


def _order(positions: np.ndarray, order: str, cell: float) -> np.ndarray:
    """new -> old disk index: random, as placed, or by cell column (cell wide) then height."""
    if order == "random":
        return np.random.default_rng(0).permutation(len(positions))
    if order == "as placed":
        return np.arange(len(positions))
    return np.lexsort((positions[:, 1], np.floor(positions[:, 0] / cell)))


def _relabelled(state: dict, perm: np.ndarray) -> dict:
    """The same checkpoint with disk perm[k] renamed k: per-disk rows reordered, and the disk
    indices in supports and touching pairs renamed (each pair kept as i < j; its tangential
    spring is symmetric in i and j). The run it continues differs only by rounding."""
    n = len(perm)
    new = np.empty(n, np.int64)
    new[perm] = np.arange(n)
    out = {key: value[perm] if not key.startswith("pair_") and value.ndim and len(value) == n else value
           for key, value in state.items()}
    for key in ("n_left", "n_right"):
        out[key] = np.where(out[key] >= 0, new[np.maximum(out[key], 0)], out[key])
    i, j = new[state["pair_i"]], new[state["pair_j"]]
    out["pair_i"], out["pair_j"] = np.minimum(i, j), np.maximum(i, j)
    return out


class _FallingBed:
    """The random start of a bed; each timed run replays its first FALL_STEPS steps."""

    def __init__(self, kx: int, ky: int, order: str):
        self.scene = _scene(kx, ky)
        start = Simulation.random(self.scene)
        perm = _order(start.positions, order, self.scene.diameter + self.scene.skin)
        self.start = start.positions[perm], start.velocities[perm]
        self.repeats = max(1, FALL_PARTICLE_STEPS // (self.scene.n_particles * FALL_STEPS))
        self.rebuilds = self.steps = 0  # over every timed run
        self.built = 1  # Simulations, one after another

    def describe(self) -> dict:
        return {"fill_height": self.scene.fill_height}

    def time_run(self) -> dict:
        seconds = 0.0
        for _ in range(self.repeats):
            sim = Simulation(self.scene, *self.start, events=True)
            t0 = time.process_time()
            sim.run(FALL_STEPS)
            seconds += time.process_time() - t0
            sim.take_events()
            self.rebuilds += sim.n_rebuilds
        self.built += self.repeats
        self.steps += self.repeats * FALL_STEPS
        return {"seconds": seconds, "steps": self.repeats * FALL_STEPS}

    def state(self) -> dict:
        return {"rebuilds_per_1000": 1000 * self.rebuilds / self.steps, "built": self.built}


class _DenseBed:
    """A relaxed tiled bed, relabelled and resettled at the reference dt."""

    def __init__(self, kx: int, ky: int, path: str, order: str):
        scene = _scene(kx, ky)
        state = dict(np.load(path))
        perm = _order(state["positions"], order, scene.diameter + scene.skin)
        self.sim = Simulation.from_checkpoint(scene, _relabelled(state, perm), events=True)
        for _ in range(0, RESETTLE_STEPS, CHUNK):
            self.sim.run(CHUNK)
            self.sim.take_events()
        self.steps = max(1, DENSE_PARTICLE_STEPS // scene.n_particles)
        self.start = self.sim.step, self.sim.n_rebuilds

    def describe(self) -> dict:
        return {"height": float(self.sim.positions[:, 1].max()) + self.sim.scene.radius}

    def time_run(self) -> dict:
        t0 = time.process_time()
        self.sim.run(self.steps)
        seconds = time.process_time() - t0
        self.sim.take_events()
        return {"seconds": seconds, "steps": self.steps}

    def state(self) -> dict:
        sim, n = self.sim, self.sim.scene.n_particles
        steps, rebuilds = sim.step - self.start[0], sim.n_rebuilds - self.start[1]
        contacts = sim.contacts()
        return {"rebuilds_per_1000": 1000 * rebuilds / steps, "ke": sim.kinetic_energy() / n,
                "z": 2.0 * len(contacts) / n,
                "two_supports": float(np.mean((sim.n_left != UNDEFINED) & (sim.n_right != UNDEFINED))),
                "max_overlap": float(contacts["overlap"].max())}


class _Baseline:
    """What every bed's process holds anyway: interpreter, numpy, the simulator's kernels."""

    def __init__(self):
        Simulation.random(Scene(), events=True).run(10).take_events()

    def describe(self) -> dict:
        return {}

    def state(self) -> dict:
        return {}


def _deposited(seed: int) -> dict:
    """The checkpoint of the reference scene deposited from the random start of seed."""
    sim = Simulation.random(Scene(), seed=seed, events=True)
    deposit(sim)
    return sim.checkpoint()


# -- the force loop on frozen beds: how much of its cost is the branch predictor's memory --

@functools.cache
def _evaluator(flat: bool):
    """A kernel that runs compute_forces (flat: compute_forces_flat) `times` times on a frozen
    state: without advance nothing changes, so every evaluation does the same work on the same
    pattern of contacts and gaps."""

    @kernel
    def evaluate(times, pos, vel, omega, force, torque, wall_zeta, wall_touch, nbr_start, nbr_j,
                 nbr_zeta, nbr_touch, pair_i, touching, acc, p, box_y, box_v, n_touch):
        error = np.zeros(4)
        events = np.zeros((1, 4), np.int64)
        for _ in range(times):  # as sim.step's kernel calls them
            if flat:
                compute_forces_flat(pos, vel, omega, force, torque, wall_zeta, wall_touch, nbr_start, nbr_j,
                                    nbr_zeta, nbr_touch, pair_i, touching, acc, p, box_y, box_v, vel, box_v,
                                    False, False, 0, events, 0, error, n_touch, True, True, True, False)
            else:
                compute_forces(pos, vel, omega, force, torque, wall_zeta, wall_touch, nbr_start, nbr_j,
                               nbr_zeta, nbr_touch, p, box_y, box_v, vel, box_v, False, False, 0, events, 0,
                               error, n_touch, True, True, True, False)

    return evaluate


def _frozen(scene: Scene, state: dict) -> Simulation:
    sim = Simulation.from_checkpoint(scene, state, events=True)
    sim.run(1)  # builds the pair list
    sim.take_events()
    return sim


def _one_after_another(sims: list[Simulation]) -> tuple:
    """compute_forces' arguments for beds laid one after another in memory (disk k of bed b is
    disk b * n + k, each bed with its own pairs), so that one evaluation goes through them in
    turn, as the same box holding them all (copies: the beds are left as they are)."""
    n = sims[0].scene.n_particles
    used = [s._nbr_start[n] for s in sims]
    first = np.cumsum([0] + used[:-1])
    start = np.concatenate([s._nbr_start[:n] + f for s, f in zip(sims, first)] + [[sum(used)]])
    pairs = [np.concatenate([getattr(s, name)[:m] + (b * n if name == "_nbr_j" else 0)
                             for b, (s, m) in enumerate(zip(sims, used))])
             for name in ("_nbr_j", "_nbr_zeta", "_nbr_touch")]
    disks = [np.concatenate([getattr(s, name) for s in sims])
             for name in ("_pos", "_vel", "_omega", "_force", "_torque", "_wall_zeta", "_wall_touch")]
    pair_i = np.repeat(np.arange(n * len(sims)), np.diff(start))
    return (*disks, start, *pairs, pair_i, np.zeros_like(pair_i), np.zeros((n * len(sims), 3)),
            sims[0]._p, sims[0].box_height, sims[0].box_velocity, np.concatenate([s._n_touch for s in sims]))


def _probe_rows(reference: dict, others: list[dict], largest, paths: dict, banded: str | None) -> list:
    """(label, force-loop arguments, disks, contacts per disk, listed pairs per disk) per probe row."""
    ref = _frozen(Scene(), reference)
    distinct = [_frozen(Scene(), state) for state in others]
    rows = [("the reference bed", [ref]), (f"{len(distinct)} copies of it, one after another", [ref] * len(distinct)),
            (f"{len(distinct)} other deposits of the reference scene, one after another", distinct)]
    big = [(f"{largest[0]} x {largest[1]} stack", largest, paths[largest])]
    if banded is not None:
        size = (largest[0] * largest[1], 1)
        big += [(f"{size[0]} identical copies side by side", size, paths[size]),
                (f"bands of the {largest[0]} x {largest[1]} stack side by side", size, banded)]
    rows += [(label, [_frozen(_scene(*size), dict(np.load(path)))]) for label, size, path in big]
    out = []
    for label, sims in rows:
        n = sum(s.scene.n_particles for s in sims)
        contacts = sum(len(s.contacts()) for s in sims)
        pairs = sum(int(s._nbr_start[s.scene.n_particles]) for s in sims)
        out.append((label, _one_after_another(sims), n, 2 * contacts / n, pairs / n))
    return out


def _probe(rows: list) -> list:
    """Each row with its ns per disk per evaluation, nested and flat pair loops: CPU time, best of
    PROBE_ROUNDS interleaved rounds."""
    best = [[float("inf")] * 2 for _ in rows]
    for _ in range(PROBE_ROUNDS):
        for r, (_, args, n, *_) in enumerate(rows):
            times = max(1, PROBE_DISK_EVALUATIONS // n)
            results = []
            for v, flat in enumerate((False, True)):
                evaluate = _evaluator(flat)
                evaluate(1, *args)  # compiles once; warms the caches
                t0 = time.process_time()
                evaluate(times, *args)
                best[r][v] = min(best[r][v], 1e9 * (time.process_time() - t0) / (times * n))
                results.append((args[FORCE].copy(), args[TORQUE].copy()))
            if not all(np.array_equal(a, b) for a, b in zip(*results)):
                raise RuntimeError(f"the two pair loops disagree on {rows[r][0]}")
    return [(label, *ns, z, pairs) for (label, _, _, z, pairs), ns in zip(rows, best)]


def _peak_kib() -> int:
    """This process's peak RSS in KiB (VmHWM). Not ru_maxrss: Linux carries the parent's peak
    into a child across fork and exec, so every spawned child would report at least that."""
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmHWM:"))


def _child(conn, job: dict) -> None:
    if job["kind"] == "baseline":
        bed = _Baseline()
    elif job["kind"] == "falling":
        bed = _FallingBed(*job["size"], job["order"])
    else:
        bed = _DenseBed(*job["size"], job["path"], job["order"])
    conn.send(bed.describe())
    while conn.recv() == "time":
        conn.send(bed.time_run())
    peak = _peak_kib()  # before state(): contacts() builds tables that no run needs
    conn.send(dict(bed.state(), peak_kib=peak))


class _Worker:
    """A spawned process holding one bed."""

    def __init__(self, job: dict):
        self.job = job
        self.conn, child = SPAWN.Pipe()
        self.process = SPAWN.Process(target=_child, args=(child, job))
        self.process.start()

    def ready(self) -> dict:
        return self._recv()

    def time_run(self) -> dict:
        self.conn.send("time")
        return self._recv()

    def finish(self) -> dict:
        self.conn.send("stop")
        out = self._recv()
        self.process.join()
        return out

    def _recv(self) -> dict:
        try:
            return self.conn.recv()
        except EOFError:
            raise RuntimeError(f"the process of {self.job} died (its traceback is above)") from None


def _baseline_kib() -> int:
    worker = _Worker({"kind": "baseline"})
    worker.ready()
    return worker.finish()["peak_kib"]


def _measure(jobs: list[dict], rounds: int) -> list[dict]:
    """Each job's bed in its own process: what it built, its fastest of `rounds` timed runs
    (one run of every bed per round) and its state and peak RSS at the end."""
    workers = [_Worker(job) for job in jobs]  # building is not timed, so all build at once
    built = [w.ready() for w in workers]
    runs = [[w.time_run() for w in workers] for _ in range(rounds)]
    best = [min(per_bed, key=lambda r: r["seconds"] / r["steps"]) for per_bed in zip(*runs)]
    return [dict(w.job, **b, **run, **w.finish()) for w, b, run in zip(workers, built, best)]


# -- tables --

def _disks(result: dict) -> int:
    kx, ky = result["size"]
    return kx * ky * Scene().n_particles


def _ns(result: dict) -> float:
    return 1e9 * result["seconds"] / (result["steps"] * _disks(result))


def _find(results: list[dict], kind: str, size: tuple[int, int], order: str, layout: str = "tiled") -> dict:
    return next(r for r in results
                if (r["kind"], r["size"], r["order"], r.get("layout", "tiled")) == (kind, size, order, layout))


def _box(result: dict) -> str:
    return f"{Scene().box_width * result['size'][0]:.2f} x {result['height']:.1f}"


def _memory(result: dict, baseline_kib: int) -> str:
    """Peak RSS, the part above the baseline, and that per disk."""
    above = result["peak_kib"] - baseline_kib
    return f"{result['peak_kib'] / 1024:.1f} | {above / 1024:.1f} | {above * 1024 / _disks(result):,.0f}"


def _print_method(rounds: int) -> None:
    print(f"Each bed runs alone in its own spawned process, supports and events on. Falling: the first "
          f"{FALL_STEPS} steps from the random start of that size (fill fraction of the reference scene). "
          f"Dense: the deposited reference bed stacked ky high and kx wide (every other column mirrored), "
          f"relaxed at the largest stable dt until the kinetic energy per disk first falls below {RELAXED_KE:g} m g d "
          f"(at most {RELAX_MAX_TIME:g} sqrt(d/g)), then {RESETTLE_STEPS} steps at "
          f"dt = {Scene().dt:g}, disks numbered copy by copy, each copy in its deposit's order (placement numbers "
          f"them column by column). ns per particle-step in CPU time, the best "
          f"of {rounds} interleaved rounds of {FALL_PARTICLE_STEPS / 1e6:.0f} million (falling) or "
          f"{DENSE_PARTICLE_STEPS / 1e6:.0f} million (dense) particle-steps. Peak RSS (VmHWM) is that of the "
          f"dense bed's process (it loads the relaxed bed, relabels it and runs it); the baseline is a "
          f"process that imports the simulator and runs 512 disks for 10 steps.")
    print()


def _print_growth(results: list[dict], sizes, baseline_kib: int) -> None:
    print(f"| disks | box (width x bed height, d) | falling ns per particle-step | dense ns per particle-step "
          f"| peak RSS (MiB) | above baseline ({baseline_kib / 1024:.0f} MiB) | bytes per disk |")
    print("|---|---|---|---|---|---|---|")
    for size in sizes:
        f, d = _find(results, "falling", size, "as placed"), _find(results, "dense", size, "as placed")
        print(f"| {_disks(d):,} | {_box(d)} | {_ns(f):.1f} | {_ns(d):.1f} | {_memory(d, baseline_kib)} |")
    print()


def _print_conditions(results: list[dict], sizes) -> None:
    print("What the timed runs went through (rebuilds over all rounds; the dense state at the end):")
    print()
    print("| disks | falling: fill height (d), Verlet rebuilds per 1000 steps, Simulations built one after "
          "another, peak RSS (MiB) | dense: relaxation (sqrt(d/g)), rebuilds per 1000 steps, kinetic energy per "
          "disk (m g d), contacts per disk, share held by two supports, largest overlap (d) |")
    print("|---|---|---|")
    for size in sizes:
        f, d = _find(results, "falling", size, "as placed"), _find(results, "dense", size, "as placed")
        print(f"| {_disks(d):,} | {f['fill_height']:.1f}, {f['rebuilds_per_1000']:.1f}, {f['built']}, "
              f"{f['peak_kib'] / 1024:.1f} | {d['relaxed']:.1f}, {d['rebuilds_per_1000']:.2f}, {d['ke']:.1e}, {d['z']:.2f}, "
              f"{d['two_supports']:.2f}, {d['max_overlap']:.4f} |")
    print()


def _print_one_tall(results: list[dict], sizes, baseline_kib: int) -> None:
    largest = sizes[-1]
    print("Control: the same numbers of disks in dense beds one copy tall: kx * ky identical copies side by "
          "side (mirrored in turn), disks numbered as in the table above; and, last row, the relaxed "
          f"{largest[0]} x {largest[1]} stack cut into {largest[1]} bands of equal count by height, laid side "
          "by side on the base and relaxed (a bed one copy tall that is not a tiling):")
    print()
    print(f"| disks | bed | box (width x bed height, d) | dense ns per particle-step | kinetic energy per disk (m g d) "
          f"| share held by two supports | peak RSS (MiB) | above baseline ({baseline_kib / 1024:.0f} MiB) "
          f"| bytes per disk |")
    print("|---|---|---|---|---|---|---|---|---|")
    rows = [(_find(results, "dense", (kx * ky, 1), "as placed"), "identical copies") for kx, ky in sizes]
    banded = _find(results, "dense", (largest[0] * largest[1], 1), "as placed", "bands")
    rows.append((banded, f"bands of the stack (relaxed {banded['relaxed']:.1f} sqrt(d/g))"))
    for d, label in rows:
        print(f"| {_disks(d):,} | {label} | {_box(d)} | {_ns(d):.1f} | {d['ke']:.1e} | {d['two_supports']:.2f} "
              f"| {_memory(d, baseline_kib)} |")
    print()


def _print_probe(probed: list, seeds: range) -> None:
    print(f"The force loop alone (forces of the state as it is, nothing advanced) "
          f"evaluated again and again on frozen beds: ns per disk per evaluation in CPU time, the best of "
          f"{PROBE_ROUNDS} interleaved rounds of {PROBE_DISK_EVALUATIONS / 1e6:.0f} million disk-evaluations. "
          f"Beds one after another are laid out in memory as one bed (disk k of bed b is disk "
          f"b * {Scene().n_particles} + k), so "
          f"one evaluation goes through them in turn; the other deposits are the reference scene from seeds "
          f"{seeds.start}-{seeds.stop - 1}, and the large beds are the dense beds above. Nested: "
          f"sim.step.compute_forces, a loop over each disk's pairs; flat: compute_forces_flat, which gathers "
          f"the touching pairs from the whole list without a branch and then goes through them, which beds of {FLAT_PAIRS_FROM:,} disks or more run (the tables above). Both gave "
          f"the same forces bit for bit on every row (checked).")
    print()
    print("| beds | ns per disk, nested pair loop | flat pair loops | contacts per disk | listed pairs per disk |")
    print("|---|---|---|---|---|")
    for label, nested, flat, z, pairs in probed:
        print(f"| {label} | {nested:.1f} | {flat:.1f} | {z:.2f} | {pairs:.2f} |")
    print()


def _print_orders(results: list[dict], largest: tuple[int, int]) -> None:
    cell = Scene().diameter + Scene().skin
    rows = (("as placed (column by column) and as the tiling leaves them", "as placed", "as placed"),
            ("a random permutation (statistically the placement's order before it was sorted)", "random", "random"),
            (f"by cell column ({cell:g} d wide), then height (falling: as placed, the same order)",
             "as placed", "by cell"))
    n = largest[0] * largest[1] * Scene().n_particles
    print(f"The {n:,}-disk beds, same states, with their disks stored in another order:")
    print()
    print("| disk order | falling ns per particle-step | dense ns per particle-step | dense peak RSS (MiB) |")
    print("|---|---|---|---|")
    for label, falling, dense in rows:
        f, d = _find(results, "falling", largest, falling), _find(results, "dense", largest, dense)
        print(f"| {label} | {_ns(f):.1f} | {_ns(d):.1f} | {d['peak_kib'] / 1024:.1f} |")
    print()
