"""The public simulator: a scene's state, advanced by the numba kernel in chunks of steps.

    sim = Simulation.random(Scene(), seed=3)        # the paper's random start
    sim.run(10_000)                                 # or run_until(...), run_until_settled(...)
    sim.positions, sim.velocities, sim.spins, sim.contacts(), sim.n_left, sim.n_right

Python only runs between chunks; every per-step loop is inside sim.step.run_steps.
"""
from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Callable

import numpy as np

from sim import box, step as kernel
from sim.errors import ConfigError, SimulationError
from sim.neighbours import build_pairs
from sim.params import G_X, G_Y, RADIUS, SKIN, WIDTH, pack
from sim.placement import random_bed
from sim.scene import Scene
from tracker.events import UNDEFINED, WALL_NAMES, EventBatch, contact_batch, support_batch

CONTACT = np.dtype([("i", "<i8"), ("j", "<i8"), ("overlap", "<f8"), ("zeta", "<f8"),
                    ("f_n", "<f8"), ("f_t", "<f8")])

# Half-list pairs per disk reserved at start; a dense bed with skin 0.2 d needs about 3.
PAIRS_PER_DISK = 8
# Rows of the event buffers beyond the worst case of one step (every pair and slot flips).
EVENT_ROWS = 1 << 16

# The paper's settle criterion: supports unchanged for 10^4 steps (Sec. IV) ...
SETTLE_STEPS = 10_000
# ... counted only while the kinetic energy per disk is below this (in m g d). A bed in free
# flight after a strong tap keeps every support undefined, hence "unchanged", for longer than
# 10^4 steps; it moves at about A w ~ 1 sqrt(g d) and is below 1e-4 (speed 0.014) only within
# 0.014 sqrt(d/g) = 140 steps of its apex. A resting bed sits near 1e-7.
SETTLE_KE = 1e-4


@dataclass(frozen=True)
class SettleResult:
    """How a run_until_settled ended: settled (True) or stopped at max_steps (False)."""

    settled: bool
    steps: int


class Simulation:
    """Disks of one scene in its box: positions, velocities, spins, contacts, supports."""

    def __init__(self, scene: Scene, positions, velocities=None, spins=None, angles=None,
                 supports: bool = True, events: bool = False,
                 event_sink: Callable[[EventBatch], None] | None = None):
        if not isinstance(scene, Scene):
            raise TypeError(f"a Simulation takes a sim.Scene, got {type(scene).__name__}")
        if not isinstance(supports, (bool, np.bool_)) or not isinstance(events, (bool, np.bool_)):
            raise TypeError("supports and events must be True or False")
        n = scene.n_particles
        self.scene = scene
        self._pos = _array(positions, (n, 2), "positions")
        self._vel = _array(velocities, (n, 2), "velocities")
        self._omega = _array(spins, (n,), "spins")
        self._angle = _array(angles, (n,), "angles")
        if np.any(self._pos[:, 0] < 0) or np.any(self._pos[:, 0] > scene.box_width) or np.any(self._pos[:, 1] < 0):
            raise ConfigError(f"a disk centre lies outside the box 0 <= x <= {scene.box_width}, y >= 0")
        if not scene.rotation and np.any(self._omega != 0.0):
            raise ConfigError("spins must be zero in a scene with rotation = false (its disks never spin)")
        self._p = pack(scene)
        self._force = np.zeros((n, 2))
        self._torque = np.zeros(n)
        self._wall_zeta = np.zeros((n, kernel.WALLS))
        self._wall_touch = np.zeros((n, kernel.WALLS), np.uint8)
        self._n_left = np.full(n, UNDEFINED, np.int64)
        self._n_right = np.full(n, UNDEFINED, np.int64)
        self._n_touch = np.zeros(n, np.int64)
        self._vel_pred = np.zeros((n, 2))
        self._acc = np.zeros((n, 3))  # compute_forces_flat's sums per disk
        self._alloc_pairs(PAIRS_PER_DISK * n)
        self._ref_pos = np.zeros((n, 2))
        self._motion = box.AT_REST.copy()
        self._clock = np.zeros(3)
        self._counters = np.zeros(kernel.N_COUNTERS, np.int64)
        self._counters[kernel.NEED_REBUILD] = 1
        self._error = np.zeros(4)
        self.track_supports = bool(supports)
        self.record_events = bool(events or event_sink is not None)
        self._sink = event_sink
        self._pending: list[EventBatch] = []
        self._alloc_events()
        self._check_overlaps()

    def _check_overlaps(self) -> None:
        """Disks placed overlapping beyond max_overlap are refused here: the first step would stop
        on them with a message that blames the time step."""
        try:
            contacts = self.contacts()
        except ValueError as exc:  # two centres at one point: contact_table's one division
            raise ConfigError(str(exc)) from None
        limit = self.scene.max_overlap * self.scene.diameter
        if len(contacts) and contacts["overlap"].max() > limit:
            c = contacts[int(np.argmax(contacts["overlap"]))]
            partner = WALL_NAMES.get(int(c["j"]), f"disk {int(c['j'])}")
            raise ConfigError(f"disk {int(c['i'])} is placed overlapping {partner} by {c['overlap'] / self.scene.diameter:.3g} d, "
                              f"more than scene.max_overlap = {self.scene.max_overlap} d")

    @classmethod
    def random(cls, scene: Scene, seed: int | None = None, **kwargs) -> "Simulation":
        """The paper's initial bed: random non-overlapping placement, Gaussian velocities."""
        if seed is not None:
            scene = scene.replace(seed=seed)  # checked as a scene's own, and what sim.scene says
        positions, velocities = random_bed(scene, scene.seed)
        return cls(scene, positions, velocities, **kwargs)

    # -- reading the state (copies, so that the caller cannot desynchronise the kernel) --
    @property
    def positions(self) -> np.ndarray:
        return self._pos.copy()

    @property
    def velocities(self) -> np.ndarray:
        return self._vel.copy()

    @property
    def spins(self) -> np.ndarray:
        return self._omega.copy()

    @property
    def angles(self) -> np.ndarray:
        return self._angle.copy()

    @property
    def n_left(self) -> np.ndarray:
        """Left support of each disk: a disk index, -1 wall or base, -2 undefined (Sec. III)."""
        return self._n_left.copy()

    @property
    def n_right(self) -> np.ndarray:
        """Right support of each disk: a disk index, -1 wall or base, -2 undefined (Sec. III)."""
        return self._n_right.copy()

    @property
    def time(self) -> float:
        return float(self._clock[kernel.TIME])

    @property
    def step(self) -> int:
        return int(self._counters[kernel.STEP])

    @property
    def box_height(self) -> float:
        return float(self._clock[kernel.BOX_Y])

    @property
    def box_velocity(self) -> float:
        return float(self._clock[kernel.BOX_V])

    @property
    def n_rebuilds(self) -> int:
        """Verlet-list rebuilds since this Simulation was made (a restore's first one included)."""
        return int(self._counters[kernel.REBUILDS])

    @property
    def unchanged_steps(self) -> int:
        """Steps since the supports last changed (or the box moved, or the bed was not at rest)."""
        return int(self._counters[kernel.UNCHANGED])

    @property
    def protocol_cap_hits(self) -> int:
        """Times a disk's protocol iteration hit its pass limit without a fixed point (expect 0)."""
        return int(self._counters[kernel.STUCK])

    def contacts(self) -> np.ndarray:
        """Current contacts (overlap > 0): i, j (j < 0 a wall), overlap, spring zeta, F_n, F_t."""
        nbr_start, nbr_j, nbr_zeta = self._pair_list()
        rows = kernel.contact_table(self._pos, self._vel, self._omega, self._wall_zeta,
                                    nbr_start, nbr_j, nbr_zeta, self._p,
                                    self._clock[kernel.BOX_Y], self._clock[kernel.BOX_V])
        out = np.zeros(len(rows), CONTACT)
        for c, name in enumerate(CONTACT.names):
            out[name] = rows[:, c]
        return out

    def _pair_list(self):
        """The pairs the next step will see. The kernel builds its list lazily, at the first step
        after a start, a restore or a move, so until then a temporary one is built here (the
        state is left as it is: the kernel rebuilds the same list)."""
        if not self._counters[kernel.NEED_REBUILD]:
            return self._nbr_start, self._nbr_j, self._nbr_zeta
        n = self.scene.n_particles
        cutoff = 2.0 * self._p[RADIUS] + self._p[SKIN]
        capacity = len(self._nbr_j)
        while True:
            start, j = np.zeros(n + 1, np.int64), np.zeros(capacity, np.int64)
            zeta, touch = np.zeros(capacity), np.zeros(capacity, np.uint8)
            if build_pairs(self._pos, cutoff, self._p[WIDTH], self._nbr_start, self._nbr_j, self._nbr_zeta,
                           self._nbr_touch, start, j, zeta, touch) >= 0:
                return start, j, zeta
            capacity *= 2

    def kinetic_energy(self) -> float:
        s = self.scene
        return float(0.5 * s.mass * np.sum(self._vel**2) + 0.5 * s.inertia * np.sum(self._omega**2))

    def potential_energy(self) -> float:
        """Gravity (from the base at rest) plus the normal and tangential springs."""
        s, c = self.scene, self.contacts()
        g = self._p[[G_X, G_Y]]
        gravity = -s.mass * float(np.sum(self._pos @ g))
        return gravity + float(0.5 * s.k_n * np.sum(c["overlap"] ** 2) + 0.5 * s.k_s * np.sum(c["zeta"] ** 2))

    # -- driving --
    def set_box_motion(self, motion: box.SineTap | None) -> None:
        """Prescribe the box height y(t) (None: at rest at y = 0). A tap's t_start is simulation
        time (self.time): one that started before now is refused (it would be over, a no-op, or
        start with the box in mid-air)."""
        if motion is not None and not isinstance(motion, box.SineTap):
            raise TypeError(f"set_box_motion takes a SineTap or None, got {type(motion).__name__}")
        if motion is not None and motion.t_start < self.time:
            raise ValueError(f"this tap starts at t = {motion.t_start:g}, before the simulation's time {self.time:g}: "
                             "t_start is simulation time (use SineTap.from_gamma(gamma, t_start=sim.time))")
        self._motion = box.AT_REST.copy() if motion is None else motion.array()

    def run(self, n_steps: int) -> "Simulation":
        """Advance n_steps time steps (events, if recorded, reach the sink before returning)."""
        self._advance(_count(n_steps, "n_steps"), settle_steps=0, ke_per_disk=SETTLE_KE)
        return self

    def run_until(self, condition: Callable[["Simulation"], bool], max_steps: int,
                  check_every: int = 1000) -> bool:
        """Run until condition(self) holds (checked every check_every steps) or max_steps pass.

        Returns whether the condition was met.
        """
        max_steps, check_every = _count(max_steps, "max_steps"), _count(check_every, "check_every", 1)
        done = 0
        while done < max_steps:
            chunk = min(check_every, max_steps - done)
            self.run(chunk)
            done += chunk
            if condition(self):
                return True
        return False

    def run_until_settled(self, max_steps: int, settle_steps: int = SETTLE_STEPS,
                          ke_per_disk: float = SETTLE_KE, progress: Callable[["Simulation"], None] | None = None,
                          progress_every: int = 50_000) -> SettleResult:
        """Run until the supports are unchanged for settle_steps steps (the paper's criterion,
        counted once the box is at rest and the kinetic energy per disk is below ke_per_disk),
        or until max_steps steps have passed."""
        if not self.track_supports:
            raise ValueError("run_until_settled needs a Simulation with supports=True")
        max_steps, progress_every = _count(max_steps, "max_steps"), _count(progress_every, "progress_every", 1)
        settle_steps = _count(settle_steps, "settle_steps", 1)
        if isinstance(ke_per_disk, bool) or not isinstance(ke_per_disk, numbers.Real) or not ke_per_disk > 0:
            raise ValueError(f"ke_per_disk must be a positive number (inf: no guard), got {ke_per_disk!r}")
        start = self.step
        while self.step - start < max_steps:
            chunk = min(progress_every, max_steps - (self.step - start))
            if self._advance(chunk, settle_steps, ke_per_disk):
                return SettleResult(True, self.step - start)
            if progress is not None:
                progress(self)
        return SettleResult(False, self.step - start)

    def take_events(self) -> EventBatch:
        """Events recorded since the last call (when no sink was given)."""
        batches, self._pending = self._pending, []
        return EventBatch.concatenate(batches)

    # -- checkpoints: everything the next step depends on --
    def checkpoint(self) -> dict[str, np.ndarray]:
        """The state as named arrays; from_checkpoint continues it bit for bit."""
        n = self.scene.n_particles
        m = int(self._nbr_start[n])
        touching = self._nbr_touch[:m] != 0
        owner = np.repeat(np.arange(n), np.diff(self._nbr_start))
        # The pair list is not saved, so a restore rebuilds it: the rebuild flag and count tell
        # about this Simulation's list, not about the bed, and kept here they would make the log
        # of a resumed run differ from that of a run never interrupted.
        counters = self._counters.copy()
        counters[kernel.NEED_REBUILD], counters[kernel.REBUILDS] = 1, 0
        return {
            "positions": self._pos.copy(), "velocities": self._vel.copy(), "spins": self._omega.copy(),
            "angles": self._angle.copy(), "forces": self._force.copy(), "torques": self._torque.copy(),
            "n_left": self._n_left.copy(), "n_right": self._n_right.copy(),
            "pair_i": owner[touching], "pair_j": self._nbr_j[:m][touching].copy(),
            "pair_zeta": self._nbr_zeta[:m][touching].copy(),
            "wall_zeta": self._wall_zeta.copy(), "wall_touch": self._wall_touch.astype(np.int64),
            "clock": self._clock.copy(), "counters": counters, "motion": self._motion.copy(),
        }

    @classmethod
    def from_checkpoint(cls, scene: Scene, state: dict, **kwargs) -> "Simulation":
        """A Simulation that continues a checkpoint exactly (the pair list is rebuilt; pairs
        that do not touch carry nothing, so any list gives the same bits)."""
        n = scene.n_particles
        try:
            # A log stores each array flat (pipeline.log_schema): row-major, as checkpoint() has it.
            state = {**state, **{key: np.reshape(state[key], shape) for key, shape in
                                 (("positions", (n, 2)), ("velocities", (n, 2)), ("forces", (n, 2)),
                                  ("wall_zeta", (n, kernel.WALLS)), ("wall_touch", (n, kernel.WALLS)))
                                 if np.ndim(state[key]) == 1 and np.size(state[key]) == np.prod(shape)}}
            sim = cls(scene, state["positions"], state["velocities"], state["spins"], state["angles"], **kwargs)
            sim._force[:] = _array(state["forces"], (n, 2), "forces")
            sim._torque[:] = _array(state["torques"], (n,), "torques")
            # The kernels index with these without bounds checks (an index out of range is a
            # crash of the interpreter, not an error), so each is checked here.
            sim._n_left[:] = _indices(state["n_left"], (n,), UNDEFINED, n - 1, "n_left")
            sim._n_right[:] = _indices(state["n_right"], (n,), UNDEFINED, n - 1, "n_right")
            if np.any(sim._n_left == np.arange(n)) or np.any(sim._n_right == np.arange(n)):
                raise ValueError("a disk is its own support")
            sim._wall_zeta[:] = _array(state["wall_zeta"], (n, kernel.WALLS), "wall_zeta")
            sim._wall_touch[:] = _indices(state["wall_touch"], (n, kernel.WALLS), 0, 1, "wall_touch")
            sim._clock[:] = _array(state["clock"], (3,), "clock")
            sim._counters[:] = _indices(state["counters"], (kernel.N_COUNTERS,), 0, None, "counters")
            sim._motion = box.motion_array(state["motion"])
            m = len(np.asarray(state["pair_i"]))
            pair_i = _indices(state["pair_i"], (m,), 0, n - 1, "pair_i")
            pair_j = _indices(state["pair_j"], (m,), 0, n - 1, "pair_j")
            pair_zeta = _array(state["pair_zeta"], (m,), "pair_zeta")
            if np.any(pair_i >= pair_j) or len(np.unique(pair_i * n + pair_j)) != m:
                raise ValueError("pairs must be distinct (i, j) with i < j")
        except (KeyError, ValueError, TypeError) as exc:
            raise ConfigError(f"checkpoint does not fit this scene: {exc}") from None
        # Seed a pair list holding just the touching pairs; the forced rebuild merges them in.
        order = np.lexsort((pair_j, pair_i))
        counts = np.bincount(pair_i, minlength=n)
        if len(order) > len(sim._nbr_j):
            sim._alloc_pairs(2 * len(order))
        sim._nbr_start[1:] = np.cumsum(counts)
        sim._nbr_j[:len(order)] = pair_j[order]
        sim._nbr_zeta[:len(order)] = pair_zeta[order]
        sim._nbr_touch[:len(order)] = 1
        sim._counters[kernel.NEED_REBUILD] = 1  # FORCES_VALID is the checkpoint's: 0 before a first step
        return sim

    def reset_clock(self) -> None:
        """Start counting steps and time from zero (a new bed from a saved configuration);
        only allowed with the box at rest."""
        if self._motion[box.KIND] != box.REST:
            raise ValueError("reset_clock needs the box at rest")
        self._counters[kernel.STEP] = 0
        self._counters[kernel.UNCHANGED] = 0
        self._clock[kernel.TIME] = 0.0

    # -- internals --
    def _advance(self, n_steps: int, settle_steps: int, ke_per_disk: float) -> bool:
        """Run the kernel for up to n_steps (checked by the caller); True if it stopped because
        the bed settled."""
        settle = np.array([float(settle_steps), float(ke_per_disk)])
        left = int(n_steps)
        while left > 0:
            status, done, n_ev, n_sup = kernel.kernel_for(self._features())(
                self._pos, self._vel, self._angle, self._omega, self._force, self._torque,
                self._wall_zeta, self._wall_touch, self._nbr_start, self._nbr_j, self._nbr_zeta,
                self._nbr_touch, self._scr_start, self._scr_j, self._scr_zeta, self._scr_touch,
                self._ref_pos, self._full_start, self._full_j, self._n_left, self._n_right,
                self._p, self._motion, self._clock, self._counters, settle,
                self._events, self._sup_events, left, self._error, self._n_touch,
                self._vel_pred, self._pair_i, self._touching, self._acc)
            left -= done
            if n_ev or n_sup:
                self._deliver(EventBatch(contact_batch(self._events[:n_ev].copy()),
                                         support_batch(self._sup_events[:n_sup].copy())))
            if status == kernel.SETTLED:
                return True
            if status == kernel.GROW_PAIRS:
                self._alloc_pairs(2 * len(self._nbr_j), keep=True)
                self._alloc_events()
            elif status not in (kernel.DONE, kernel.EVENTS_FULL):
                raise SimulationError(self._error_message(status))
        return False

    def _features(self) -> kernel.Features:
        """The kernel variant this scene and run need: nothing it does not use is compiled in."""
        s = self.scene
        return kernel.Features(friction=s.mu > 0.0, rotation=s.rotation,
                               supports=self.track_supports, events=self.record_events,
                               predict=s.dashpot_velocity == "predicted",
                               flat=s.n_particles >= kernel.FLAT_PAIRS_FROM)

    def _deliver(self, batch: EventBatch) -> None:
        if self._sink is not None:
            self._sink(batch)
        else:
            self._pending.append(batch)

    def _alloc_events(self) -> None:
        n = self.scene.n_particles
        self._events = np.zeros((EVENT_ROWS + len(self._nbr_j) + kernel.WALLS * n, 4), np.int64)
        self._sup_events = np.zeros((EVENT_ROWS + 2 * n, 5), np.int64)

    def _alloc_pairs(self, capacity: int, keep: bool = False) -> None:
        n = self.scene.n_particles
        old = (self._nbr_start, self._nbr_j, self._nbr_zeta, self._nbr_touch) if keep else None
        self._nbr_start = np.zeros(n + 1, np.int64)
        self._nbr_j = np.zeros(capacity, np.int64)
        self._nbr_zeta = np.zeros(capacity)
        self._nbr_touch = np.zeros(capacity, np.uint8)
        if old is not None:
            m = old[0][n]
            self._nbr_start[:] = old[0]
            self._nbr_j[:m], self._nbr_zeta[:m], self._nbr_touch[:m] = old[1][:m], old[2][:m], old[3][:m]
        self._scr_start = np.zeros(n + 1, np.int64)
        self._scr_j = np.zeros(capacity, np.int64)
        self._scr_zeta = np.zeros(capacity)
        self._scr_touch = np.zeros(capacity, np.uint8)
        self._full_start = np.zeros(n + 1, np.int64)
        self._full_j = np.zeros(2 * capacity, np.int64)
        # For compute_forces_flat, allocated in every bed so that any variant can run (tests
        # and benchmarks force it); a bed on the nested loop never touches them. The kernel
        # fills pair_i whenever it builds the list, which it does first after an allocation.
        self._pair_i = np.zeros(capacity, np.int64)
        self._touching = np.zeros(capacity, np.int64)

    def _error_message(self, status: int) -> str:
        step, i, j, value = self._error
        step, i, j = int(step), int(i), int(j)
        limit = self.scene.max_overlap
        if status == kernel.ERR_OVERLAP:
            partner = WALL_NAMES.get(j, f"disk {j}")
            return (f"step {step}: disk {i} overlaps {partner} by {value / self.scene.diameter:.6g} d, more than "
                    f"scene.max_overlap = {limit} d (an impact too fast for dt = {self.scene.dt:g}, "
                    f"or springs too soft for the load)")
        if status == kernel.ERR_NONFINITE:
            return (f"step {step}: disk {i} has a non-finite position or velocity "
                    f"(the integration diverged; reduce scene.dt)")
        return f"step {step}: simulation stopped with kernel status {status}"


# More steps than any run takes (10^4 taps of 3 million steps are 3e10), well inside int64.
MAX_STEPS = 10**15


def _count(value, name: str, least: int = 0) -> int:
    """A step count given by the caller, as an int: at least `least`, an integer, not a bool."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if not least <= value <= MAX_STEPS:
        raise ValueError(f"{name} must lie in {least} .. {MAX_STEPS:.0e}, got {value}")
    return int(value)


def _indices(values, shape, low: int, high: int | None, name: str) -> np.ndarray:
    """Integers of this shape in low .. high (no upper bound for None), as int64."""
    out = np.asarray(values)
    if out.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {out.shape}")
    if out.size and out.dtype.kind not in "iu":
        raise ValueError(f"{name} must be integers, got {out.dtype}")
    out = out.astype(np.int64)
    if out.size and (out.min() < low or (high is not None and out.max() > high)):
        raise ValueError(f"{name} must lie in {low} .. {high if high is not None else 'any'}")
    return out


def _array(values, shape, name) -> np.ndarray:
    if values is None:
        return np.zeros(shape)
    try:
        out = np.array(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be numbers of shape {shape}") from None
    if out.shape != shape:  # not reshaped: x and y given as two rows would become other disks
        raise ConfigError(f"{name} must have shape {shape} (one row per disk), got {out.shape}")
    if not np.all(np.isfinite(out)):
        raise ConfigError(f"{name} contain a non-finite value")
    return np.ascontiguousarray(out)
