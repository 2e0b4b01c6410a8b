"""The public simulator: a scene's state, advanced by the numba kernel in chunks of steps.

    sim = Simulation.random(Scene(), seed=3)        # the paper's random start
    sim.run(10_000)                                 # or sim.run_until(cond, max_steps=...)
    sim.positions, sim.velocities, sim.spins, sim.contacts()

Python only runs between chunks; every per-step loop is inside sim.step.run_steps.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from sim import box, step as kernel
from sim.errors import ConfigError, SimulationError
from sim.params import G_X, G_Y, pack
from sim.placement import random_bed
from sim.scene import Scene
from tracker.events import WALL_NAMES, contact_batch

CONTACT = np.dtype([("i", "<i8"), ("j", "<i8"), ("overlap", "<f8"), ("zeta", "<f8"),
                    ("f_n", "<f8"), ("f_t", "<f8")])

# Half-list pairs per disk reserved at start; a dense bed with skin 0.3 d needs about 3.
PAIRS_PER_DISK = 8
# Rows of the event buffer beyond the worst case of one step (every pair and wall slot flips).
EVENT_ROWS = 1 << 16


class Simulation:
    """Disks of one scene in its box: positions, velocities, spins, contacts, box motion."""

    def __init__(self, scene: Scene, positions, velocities=None, spins=None, angles=None,
                 events: bool = False, event_sink: Callable[[np.ndarray], None] | None = None):
        n = scene.n_particles
        self.scene = scene
        self._pos = _array(positions, (n, 2), "positions")
        self._vel = _array(velocities, (n, 2), "velocities")
        self._omega = _array(spins, (n,), "spins")
        self._angle = _array(angles, (n,), "angles")
        if np.any(self._pos[:, 0] < 0) or np.any(self._pos[:, 0] > scene.box_width) or np.any(self._pos[:, 1] < 0):
            raise ConfigError(f"a disk centre lies outside the box 0 <= x <= {scene.box_width}, y >= 0")
        self._p = pack(scene)
        self._force = np.zeros((n, 2))
        self._torque = np.zeros(n)
        self._wall_zeta = np.zeros((n, kernel.WALLS))
        self._wall_touch = np.zeros((n, kernel.WALLS), np.uint8)
        self._alloc_pairs(PAIRS_PER_DISK * n)
        self._ref_pos = np.zeros((n, 2))
        self._motion = box.AT_REST.copy()
        self._clock = np.zeros(3)
        self._counters = np.zeros(4, np.int64)
        self._counters[kernel.NEED_REBUILD] = 1
        self._error = np.zeros(4)
        self.record_events = bool(events or event_sink is not None)
        self._sink = event_sink
        self._pending: list[np.ndarray] = []
        self._events = np.zeros((self._event_rows(), 4), np.int64)

    @classmethod
    def random(cls, scene: Scene, seed: int | None = None, **kwargs) -> "Simulation":
        """The paper's initial bed: random non-overlapping placement, Gaussian velocities."""
        positions, velocities = random_bed(scene, scene.seed if seed is None else seed)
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
        return int(self._counters[kernel.REBUILDS])

    def contacts(self) -> np.ndarray:
        """Current contacts (overlap > 0): i, j (j < 0 a wall), overlap, spring zeta, F_n, F_t."""
        rows = kernel.contact_table(self._pos, self._vel, self._omega, self._wall_zeta, self._wall_touch,
                                    self._nbr_start, self._nbr_j, self._nbr_zeta, self._p,
                                    self._clock[kernel.BOX_Y], self._clock[kernel.BOX_V])
        out = np.zeros(len(rows), CONTACT)
        for c, name in enumerate(CONTACT.names):
            out[name] = rows[:, c]
        return out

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
        """Prescribe the box height y(t) (None: at rest at y = 0)."""
        self._motion = box.AT_REST.copy() if motion is None else motion.array()

    def run(self, n_steps: int) -> "Simulation":
        """Advance n_steps time steps (events, if recorded, reach the sink before returning)."""
        if n_steps < 0:
            raise ValueError("n_steps must not be negative")
        left = int(n_steps)
        while left > 0:
            status, done, n_ev = kernel.run_steps(
                self._pos, self._vel, self._angle, self._omega, self._force, self._torque,
                self._wall_zeta, self._wall_touch, self._nbr_start, self._nbr_j, self._nbr_zeta,
                self._nbr_touch, self._scr_start, self._scr_j, self._scr_zeta, self._scr_touch,
                self._ref_pos, self._p, self._motion, self._clock, self._counters,
                self.record_events, self._events, left, self._error)
            left -= done
            if n_ev:
                self._deliver(self._events[:n_ev].copy())
            if status == kernel.GROW_PAIRS:
                self._alloc_pairs(2 * len(self._nbr_j), keep=True)
                self._events = np.zeros((self._event_rows(), 4), np.int64)
            elif status not in (kernel.DONE, kernel.EVENTS_FULL):
                raise SimulationError(self._error_message(status))
        return self

    def run_until(self, condition: Callable[["Simulation"], bool], max_steps: int,
                  check_every: int = 1000) -> bool:
        """Run until condition(self) holds (checked every check_every steps) or max_steps pass.

        Returns whether the condition was met.
        """
        done = 0
        while done < max_steps:
            chunk = min(check_every, max_steps - done)
            self.run(chunk)
            done += chunk
            if condition(self):
                return True
        return False

    def take_events(self) -> np.ndarray:
        """Contact events recorded since the last call (when no sink was given)."""
        batches, self._pending = self._pending, []
        return np.concatenate(batches) if batches else contact_batch(np.zeros((0, 4), np.int64))

    # -- internals --
    def _deliver(self, rows: np.ndarray) -> None:
        batch = contact_batch(rows)
        if self._sink is not None:
            self._sink(batch)
        else:
            self._pending.append(batch)

    def _event_rows(self) -> int:
        return EVENT_ROWS + len(self._nbr_j) + kernel.WALLS * self.scene.n_particles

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

    def _error_message(self, status: int) -> str:
        step, i, j, value = self._error
        step, i, j = int(step), int(i), int(j)
        limit = self.scene.max_overlap
        if status == kernel.ERR_OVERLAP:
            partner = WALL_NAMES.get(j, f"disk {j}")
            return (f"step {step}: disk {i} overlaps {partner} by {value:.3g} d, more than "
                    f"scene.max_overlap = {limit} d (an impact too fast for dt = {self.scene.dt:g}, "
                    f"or springs too soft for the load)")
        if status == kernel.ERR_NONFINITE:
            return (f"step {step}: disk {i} has a non-finite position or velocity "
                    f"(the integration diverged; reduce scene.dt)")
        return f"step {step}: simulation stopped with kernel status {status}"


def _array(values, shape, name) -> np.ndarray:
    if values is None:
        return np.zeros(shape)
    try:
        out = np.array(values, dtype=np.float64).reshape(shape)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be numbers of shape {shape}") from None
    if not np.all(np.isfinite(out)):
        raise ConfigError(f"{name} contain a non-finite value")
    return np.ascontiguousarray(out)
