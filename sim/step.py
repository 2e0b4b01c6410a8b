"""Velocity-Verlet time stepping of disks in a box, with contact events, in one numba kernel.

One call advances many steps without returning to Python. Each step: the pair list rebuilt
at the positions after the coming drift if that drift would take a disk more than skin/2 from
where the list was built (sim.neighbours), half kick with the forces of the previous step,
drift, move the box to y(t + dt), forces at the new positions
(dashpots see the velocity predicted at the step, or, as in LAMMPS, the half-step velocity),
second half kick, the safety checks, then the support protocol and the settle count.
Contact open/close events are written, when asked, into a preallocated int64 buffer of
(step, kind, i, j) rows (tracker.events.CONTACT_EVENT), only on the rare steps where a contact
changes. The kernel is compiled per Features (kernel_for): a scene without friction, rotation,
support tracking or events runs code that has none of it. The pair forces come from one of two
loops that give the same numbers bit for bit: compute_forces goes disk by disk through each
one's pairs; compute_forces_flat first gathers the touching pairs from the whole list without a
branch on which ones touch, then goes through those. The first is faster while the processor's
branch predictor has learnt which pairs touch, which it can for a small settled bed, the
second beyond that (FLAT_PAIRS_FROM disks).
"""
import functools
import math
from dataclasses import dataclass

import numpy as np
from sim.jit import helper, inlined, kernel

from sim.box import box_height, box_is_moving
from sim.forces import contact_force
from sim.neighbours import build_pairs
from sim.params import DT, G_X, G_Y, INERTIA, MASS, MAX_OVERLAP, RADIUS, SKIN, WIDTH
from sim.supports import full_rows, update_supports
from tracker.events import CLOSE, OPEN

# Beds from this many disks run compute_forces_flat (Features.flat). In a smaller bed the
# branch predictor learns which listed pairs touch, since a settled bed tests the same pairs
# with the same outcomes step after step, and the nested loop is faster; a larger bed's
# pattern is beyond it. With the growth benchmark's force-loop probe (pipeline/bench_growth.py)
# run ad hoc on 4 and 8 beds on the machine of 2026-12-12: 4 different 512-disk beds one after
# another cost per disk what one bed does, 8 cost 1.4 times as much; its 32 cost 1.18-1.31
# times as much in the nested loop as in the flat ones (two runs), and 1.29 times on the
# machine of 2026-12-17 (family 6, model 167), where the reference bed cost 0.86 times as much.
FLAT_PAIRS_FROM = 4096
# Kernel return codes; the Python driver turns the error ones into SimulationError messages.
DONE, EVENTS_FULL, GROW_PAIRS, SETTLED, ERR_OVERLAP, ERR_NONFINITE = range(6)
# Slots of the int64 counters array.
STEP, NEED_REBUILD, REBUILDS, FORCES_VALID, UNCHANGED, STUCK = range(6)
N_COUNTERS = 6
# Slots of the float64 clock array.
TIME, BOX_Y, BOX_V = range(3)
WALLS = 3  # base, left wall, right wall: columns of wall_zeta / wall_touch


@helper
def _emit(events, n_ev, step, kind, i, j):
    events[n_ev, 0] = step
    events[n_ev, 1] = kind
    events[n_ev, 2] = i
    events[n_ev, 3] = j
    return n_ev + 1


@helper
def _wall_geometry(w, x, y, box_y, width, radius):
    """Overlap and unit normal (pointing at the disk) of wall w: 0 base, 1 left, 2 right."""
    if w == 0:
        return radius - (y - box_y), 0.0, 1.0
    if w == 1:
        return radius - x, 1.0, 0.0
    return radius - (width - x), -1.0, 0.0


@inlined
def _pair_force(vel, omega, vel_n, nbr_zeta, nbr_touch, p, i, j, k, dx, dy, r2, vxi, vyi, wi,
                advance, record, step, events, n_ev, error, friction, rotation, predict):
    """Force on i (fx, fy) and tangential force f_t of listed pair k = (i, j), which touches
    (r2 < d^2): Eqs. (2)-(5) along its normal; with advance its spring integrates one step and a
    pair that was not touching opens. Returns (status, event count, fx, fy, f_t)."""
    radius = p[RADIUS]
    r = math.sqrt(r2)
    overlap = 2.0 * radius - r
    if overlap > p[MAX_OVERLAP]:
        error[0], error[1], error[2], error[3] = step, i, j, overlap
        return ERR_OVERLAP, n_ev, 0.0, 0.0, 0.0
    nx = dx / r
    ny = dy / r
    vrx = vxi - vel[j, 0]
    vry = vyi - vel[j, 1]
    if predict:
        v_n = (vel_n[i, 0] - vel_n[j, 0]) * nx + (vel_n[i, 1] - vel_n[j, 1]) * ny
    else:
        v_n = vrx * nx + vry * ny
    v_t = 0.0
    if friction:
        v_t = -vrx * ny + vry * nx
        if rotation:
            v_t -= radius * (wi + omega[j])
    zeta = nbr_zeta[k]
    if advance and nbr_touch[k] == 0:
        nbr_touch[k] = 1
        zeta = 0.0
        if record:
            n_ev = _emit(events, n_ev, step, OPEN, i, j)
    f_n, f_t, zeta = contact_force(overlap, v_n, v_t, zeta, p, advance, friction)
    if advance and friction:
        nbr_zeta[k] = zeta
    return DONE, n_ev, f_n * nx - f_t * ny, f_n * ny + f_t * nx, f_t


@inlined
def _pair_closed(nbr_zeta, nbr_touch, k, i, j, record, step, events, n_ev):
    """Listed pair k = (i, j) touched at the previous step and no longer does: it closes."""
    nbr_touch[k] = 0
    nbr_zeta[k] = 0.0
    if record:
        n_ev = _emit(events, n_ev, step, CLOSE, i, j)
    return n_ev


@inlined
def _walls_and_total(i, xi, yi, vxi, vyi, wi, fxi, fyi, ti, force, torque, vel_n, wall_zeta, wall_touch,
                     p, box_y, box_v, box_v_n, advance, record, step, events, n_ev, error, n_touch,
                     friction, rotation, count, predict):
    """Disk i's wall forces added to its pair sums (fxi, fyi, ti), and the total added to its
    force and torque; returns (status, event count)."""
    radius = p[RADIUS]
    width = p[WIDTH]
    # Most disks are far from every wall and were not touching one: skip the three walls.
    if (radius - (yi - box_y) > 0.0 or radius - xi > 0.0 or radius - (width - xi) > 0.0
            or (advance and wall_touch[i, 0] | wall_touch[i, 1] | wall_touch[i, 2] != 0)):
        for w in range(WALLS):
            overlap, nx, ny = _wall_geometry(w, xi, yi, box_y, width, radius)
            if overlap > 0.0:
                if overlap > p[MAX_OVERLAP]:
                    error[0], error[1], error[2], error[3] = step, i, -1 - w, overlap
                    return ERR_OVERLAP, n_ev
                vrx = vxi
                vry = vyi - box_v
                if predict:
                    v_n = vel_n[i, 0] * nx + (vel_n[i, 1] - box_v_n) * ny
                else:
                    v_n = vrx * nx + vry * ny
                v_t = -vrx * ny + vry * nx - radius * wi if friction else 0.0
                zeta = wall_zeta[i, w]
                if advance and wall_touch[i, w] == 0:
                    wall_touch[i, w] = 1
                    zeta = 0.0
                    if record:
                        n_ev = _emit(events, n_ev, step, OPEN, i, -1 - w)
                f_n, f_t, zeta = contact_force(overlap, v_n, v_t, zeta, p, advance, friction)
                if advance and friction:
                    wall_zeta[i, w] = zeta
                fxi += f_n * nx - f_t * ny
                fyi += f_n * ny + f_t * nx
                if rotation:
                    ti -= radius * f_t
                if count:
                    n_touch[i] += 1
            elif advance and wall_touch[i, w] != 0:
                wall_touch[i, w] = 0
                wall_zeta[i, w] = 0.0
                if record:
                    n_ev = _emit(events, n_ev, step, CLOSE, i, -1 - w)
    force[i, 0] += fxi
    force[i, 1] += fyi
    if rotation:
        torque[i] += ti
    return DONE, n_ev


@inlined
def _gravity_only(force, torque, n_touch, p, rotation, count):
    """Every disk's force set to its weight, torques and contact counts to zero."""
    gx = p[G_X] * p[MASS]
    gy = p[G_Y] * p[MASS]
    for i in range(force.shape[0]):
        force[i, 0] = gx
        force[i, 1] = gy
        if rotation:
            torque[i] = 0.0
        if count:
            n_touch[i] = 0


@helper
def compute_forces(pos, vel, omega, force, torque, wall_zeta, wall_touch,
                   nbr_start, nbr_j, nbr_zeta, nbr_touch, p, box_y, box_v, vel_n, box_v_n,
                   advance, record, step, events, n_ev, error, n_touch,
                   friction, rotation, count, predict):
    """Gravity plus every contact force and torque; returns (status, event count).

    With advance the tangential springs integrate one step and touching flags (hence events)
    are updated; without it the forces of the current state are evaluated and nothing changes.
    With predict, the normal dashpots see vel_n and box_v_n (the velocities predicted at the
    step) instead of vel and box_v. The last four flags are compile-time constants of the
    calling kernel (kernel_for): code a scene does not use is left out. With count, n_touch
    receives each disk's number of contacts (walls included), which lets the support protocol
    skip disks that touch nothing.
    """
    n = pos.shape[0]
    radius = p[RADIUS]
    diam = 2.0 * radius
    d2 = diam * diam
    _gravity_only(force, torque, n_touch, p, rotation, count)
    for i in range(np.uint64(n)):
        xi = pos[i, 0]
        yi = pos[i, 1]
        vxi = vel[i, 0]
        vyi = vel[i, 1]
        wi = omega[i] if rotation else 0.0
        fxi = 0.0
        fyi = 0.0
        ti = 0.0
        # Unsigned i, k and j: numba then leaves out the negative-index wraparound that it
        # otherwise adds to every array access (a sar, an and and an add per index).
        for k in range(np.uint64(nbr_start[i]), np.uint64(nbr_start[i + 1])):
            j = np.uint64(nbr_j[k])
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            r2 = dx * dx + dy * dy
            if r2 < d2:
                status, n_ev, fx, fy, f_t = _pair_force(vel, omega, vel_n, nbr_zeta, nbr_touch, p, i, j, k,
                                                        dx, dy, r2, vxi, vyi, wi, advance, record, step,
                                                        events, n_ev, error, friction, rotation, predict)
                if status != DONE:
                    return status, n_ev
                fxi += fx
                fyi += fy
                force[j, 0] -= fx
                force[j, 1] -= fy
                if rotation:
                    ti -= radius * f_t
                    torque[j] -= radius * f_t
                if count:
                    n_touch[i] += 1
                    n_touch[j] += 1
            elif advance and nbr_touch[k] != 0:
                n_ev = _pair_closed(nbr_zeta, nbr_touch, k, i, j, record, step, events, n_ev)
        status, n_ev = _walls_and_total(i, xi, yi, vxi, vyi, wi, fxi, fyi, ti, force, torque, vel_n, wall_zeta,
                                        wall_touch, p, box_y, box_v, box_v_n, advance, record, step, events,
                                        n_ev, error, n_touch, friction, rotation, count, predict)
        if status != DONE:
            return status, n_ev
    return DONE, n_ev


@helper
def compute_forces_flat(pos, vel, omega, force, torque, wall_zeta, wall_touch,
                        nbr_start, nbr_j, nbr_zeta, nbr_touch, pair_i, touching, acc, p, box_y, box_v,
                        vel_n, box_v_n, advance, record, step, events, n_ev, error, n_touch,
                        friction, rotation, count, predict):
    """compute_forces with the pairs in flat loops, for beds too large for the branch predictor
    to learn which listed pairs touch (FLAT_PAIRS_FROM): one pass over the whole list gathers
    into `touching`, without a branch, the pairs that touch (and, with advance, those that
    touched at the previous step and may close); a second goes through the gathered pairs; a
    third, over the disks, adds the walls. pair_i holds each listed pair's i. A disk's forces
    sum in acc in the nested loop's order, so both give the same numbers bit for bit. Two
    things differ: within a step a disk's wall events come after every pair's, not after its
    own pairs'; and when several contacts overlap beyond max_overlap in one step, the error
    may name another of them (pairs are all checked before walls)."""
    n = pos.shape[0]
    radius = p[RADIUS]
    diam = 2.0 * radius
    d2 = diam * diam
    _gravity_only(force, torque, n_touch, p, rotation, count)
    m = 0
    for k in range(np.uint64(nbr_start[n])):
        i = np.uint64(pair_i[k])
        j = np.uint64(nbr_j[k])
        dx = pos[i, 0] - pos[j, 0]
        dy = pos[i, 1] - pos[j, 1]
        touching[m] = k
        if advance:
            m += (dx * dx + dy * dy < d2) | (nbr_touch[k] != 0)
        else:
            m += dx * dx + dy * dy < d2
    for i in range(np.uint64(n)):
        acc[i, 0] = 0.0
        acc[i, 1] = 0.0
        acc[i, 2] = 0.0
    for c in range(np.uint64(m)):
        k = np.uint64(touching[c])
        i = np.uint64(pair_i[k])
        j = np.uint64(nbr_j[k])
        dx = pos[i, 0] - pos[j, 0]
        dy = pos[i, 1] - pos[j, 1]
        r2 = dx * dx + dy * dy
        if r2 < d2:
            status, n_ev, fx, fy, f_t = _pair_force(vel, omega, vel_n, nbr_zeta, nbr_touch, p, i, j, k,
                                                    dx, dy, r2, vel[i, 0], vel[i, 1],
                                                    omega[i] if rotation else 0.0, advance, record, step,
                                                    events, n_ev, error, friction, rotation, predict)
            if status != DONE:
                return status, n_ev
            acc[i, 0] += fx
            acc[i, 1] += fy
            force[j, 0] -= fx
            force[j, 1] -= fy
            if rotation:
                acc[i, 2] -= radius * f_t
                torque[j] -= radius * f_t
            if count:
                n_touch[i] += 1
                n_touch[j] += 1
        else:
            n_ev = _pair_closed(nbr_zeta, nbr_touch, k, i, j, record, step, events, n_ev)
    for i in range(np.uint64(n)):
        status, n_ev = _walls_and_total(i, pos[i, 0], pos[i, 1], vel[i, 0], vel[i, 1],
                                        omega[i] if rotation else 0.0, acc[i, 0], acc[i, 1], acc[i, 2],
                                        force, torque, vel_n, wall_zeta, wall_touch, p, box_y, box_v, box_v_n,
                                        advance, record, step, events, n_ev, error, n_touch,
                                        friction, rotation, count, predict)
        if status != DONE:
            return status, n_ev
    return DONE, n_ev


@inlined
def _drifted(pos, vel, force, i, c, dt, half, inv_m):
    """Coordinate c of disk i after the next half kick and drift, computed as run_steps computes
    them (the same operations, so the same bits)."""
    return pos[i, c] + dt * (vel[i, c] + half * force[i, c] * inv_m)


@inlined
def _drift_moved2(pos, vel, force, ref_pos, i, dt, half, inv_m):
    """Squared distance from ref_pos that disk i reaches in the next drift."""
    dx = _drifted(pos, vel, force, i, 0, dt, half, inv_m) - ref_pos[i, 0]
    dy = _drifted(pos, vel, force, i, 1, dt, half, inv_m) - ref_pos[i, 1]
    return dx * dx + dy * dy


@kernel
def _build_list(ref_pos, cutoff, width, nbr_start, nbr_j, nbr_zeta, nbr_touch, scr_start, scr_j, scr_zeta,
                scr_touch, full_start, full_j, pair_i, counters, track):
    """The pair list at the positions ref_pos, springs carried over; False if it needs more room."""
    n = ref_pos.shape[0]
    m = build_pairs(ref_pos, cutoff, width, nbr_start, nbr_j, nbr_zeta, nbr_touch,
                    scr_start, scr_j, scr_zeta, scr_touch)
    if m < 0:
        return False
    nbr_start[:] = scr_start
    nbr_j[:m] = scr_j[:m]
    nbr_zeta[:m] = scr_zeta[:m]
    nbr_touch[:m] = scr_touch[:m]
    if track:
        full_rows(n, nbr_start, nbr_j, full_start, full_j)
    # Every variant fills pair_i, so that a Simulation may switch to the flat one (a test or a
    # benchmark forcing it) without a stale list: a pass over the list per rebuild, nothing per step.
    for i in range(np.uint64(n)):
        for k in range(np.uint64(nbr_start[i]), np.uint64(nbr_start[i + 1])):
            pair_i[k] = i
    counters[NEED_REBUILD] = 0
    counters[REBUILDS] += 1
    return True


@dataclass(frozen=True)
class Features:
    """What a kernel is compiled with; each False leaves that code out of the step, so that a
    scene pays only for what it uses. The box motion stays a run-time branch: it is evaluated
    once per step, not per contact, and a variant per tap phase would double the compile time."""

    friction: bool = True  # tangential springs, dashpots and the Coulomb cap (mu > 0)
    rotation: bool = True  # spins and torques
    supports: bool = True  # the support protocol and the settle count
    events: bool = False  # contact and support events written to the buffers
    predict: bool = True  # normal dashpots see the velocity predicted at the step, not the half step
    flat: bool = False  # pair forces in flat loops over the list (compute_forces_flat), for large beds


@functools.cache
def kernel_for(features: Features):
    """The run_steps kernel compiled for these features (one cached variant each)."""
    friction, rotation = features.friction, features.rotation
    track, record, predict, flat = features.supports, features.events, features.predict, features.flat

    @kernel
    def run_steps(pos, vel, angle, omega, force, torque, wall_zeta, wall_touch,
                  nbr_start, nbr_j, nbr_zeta, nbr_touch, scr_start, scr_j, scr_zeta, scr_touch,
                  ref_pos, full_start, full_j, n_left, n_right, p, motion, clock, counters, settle,
                  events, sup_events, n_steps, error, n_touch, vel_pred, pair_i, touching, acc):
        """Advance up to n_steps steps; returns (status, steps done, contact events, support events).

        With supports, the support protocol runs after every step (sim.supports). With
        settle[0] > 0 the run stops (SETTLED) once n_left/n_right have not changed for settle[0]
        steps, counted only while the box is at rest and the kinetic energy per disk is below
        settle[1]. Stops early, with the state consistent at a step boundary, when an event buffer could
        overflow in the next step (EVENTS_FULL), when the pair list needs more room
        (GROW_PAIRS), or on a safety error (ERR_*; error holds step, disk, partner, value).
        """
        n = pos.shape[0]
        dt = p[DT]
        half = 0.5 * dt
        mass = p[MASS]
        inertia = p[INERTIA]
        inv_m = 1.0 / mass
        inv_i = 1.0 / inertia
        radius = p[RADIUS]
        width = p[WIDTH]
        cutoff = 2.0 * radius + p[SKIN]
        trigger2 = (0.5 * p[SKIN]) ** 2
        settle_steps = settle[0]
        ke_limit = settle[1] * n
        n_ev = 0
        n_sup = 0
        moved2 = -1.0  # the coming drift's largest displacement from ref_pos squared; < 0: unknown
        for s in range(n_steps):
            if counters[FORCES_VALID] == 0:
                if counters[NEED_REBUILD] != 0:  # a list valid where these forces are evaluated
                    ref_pos[:, :] = pos
                    if not _build_list(ref_pos, cutoff, width, nbr_start, nbr_j, nbr_zeta, nbr_touch, scr_start,
                                       scr_j, scr_zeta, scr_touch, full_start, full_j, pair_i, counters, track):
                        return GROW_PAIRS, s, n_ev, n_sup
                # Each loop is called where it is used: behind a shared dispatching helper, which
                # LLVM left out of line, the falling bed ran at 0.96x (bench --compare).
                if flat:
                    compute_forces_flat(pos, vel, omega, force, torque, wall_zeta, wall_touch,
                                        nbr_start, nbr_j, nbr_zeta, nbr_touch, pair_i, touching, acc, p,
                                        clock[BOX_Y], clock[BOX_V], vel, clock[BOX_V], False, False,
                                        counters[STEP], events, n_ev, error, n_touch,
                                        friction, rotation, track, False)
                else:
                    compute_forces(pos, vel, omega, force, torque, wall_zeta, wall_touch,
                                   nbr_start, nbr_j, nbr_zeta, nbr_touch, p, clock[BOX_Y], clock[BOX_V],
                                   vel, clock[BOX_V], False, False, counters[STEP], events, n_ev, error,
                                   n_touch, friction, rotation, track, False)
                counters[FORCES_VALID] = 1
                moved2 = -1.0
            if moved2 < 0.0:
                moved2 = 0.0
                for i in range(np.uint64(n)):
                    moved2 = max(moved2, _drift_moved2(pos, vel, force, ref_pos, i, dt, half, inv_m))
            # The list is rebuilt at the positions this step's forces will see, computed as the
            # drift below computes them, whenever some disk would otherwise end up more than
            # skin/2 from where the list was built: then no pair that touches is ever missing,
            # whatever the skin (built before the drift, a contact could open a step late when one
            # step moves a disk by a good part of the skin).
            if counters[NEED_REBUILD] != 0 or moved2 > trigger2:
                counters[NEED_REBUILD] = 1  # until the build succeeds: a GROW_PAIRS return retries it
                for i in range(np.uint64(n)):
                    ref_pos[i, 0] = _drifted(pos, vel, force, i, 0, dt, half, inv_m)
                    ref_pos[i, 1] = _drifted(pos, vel, force, i, 1, dt, half, inv_m)
                if not _build_list(ref_pos, cutoff, width, nbr_start, nbr_j, nbr_zeta, nbr_touch, scr_start,
                                   scr_j, scr_zeta, scr_touch, full_start, full_j, pair_i, counters, track):
                    return GROW_PAIRS, s, n_ev, n_sup
            if record and (n_ev + nbr_start[n] + WALLS * n > events.shape[0]
                           or n_sup + 2 * n > sup_events.shape[0]):
                return EVENTS_FULL, s, n_ev, n_sup
            for i in range(np.uint64(n)):
                vel[i, 0] += half * force[i, 0] * inv_m
                vel[i, 1] += half * force[i, 1] * inv_m
                pos[i, 0] += dt * vel[i, 0]
                pos[i, 1] += dt * vel[i, 1]
                if predict:
                    # The velocity at the new step, to second order (Groot and Warren's modified
                    # velocity Verlet with lambda = 1), for the normal dashpots (see below).
                    vel_pred[i, 0] = vel[i, 0] + half * force[i, 0] * inv_m
                    vel_pred[i, 1] = vel[i, 1] + half * force[i, 1] * inv_m
                if rotation:
                    omega[i] += half * torque[i] * inv_i
                    angle[i] += dt * omega[i]
            step = counters[STEP] + 1
            clock[TIME] += dt
            clock[BOX_Y], clock[BOX_V] = box_height(motion, clock[TIME])
            # The dashpots see the disks' half-step velocities, so they see the box's too ...
            box_v_half = box_height(motion, clock[TIME] - half)[1]
            # ... except that with predict the normal ones see vel_pred: the half step lags by
            # dt/2, which the normal dashpot turns into a first-order error (a mass lighter by
            # gamma_n dt / 2: -7% of e_n at dt = 1e-4). The prediction halves that dashpot's
            # stability limit, which the tangential dashpots, whose fastest mode is about three
            # times faster, could not afford (sim.scene.max_stable_dt).
            if flat:
                status, n_ev = compute_forces_flat(pos, vel, omega, force, torque, wall_zeta, wall_touch,
                                                   nbr_start, nbr_j, nbr_zeta, nbr_touch, pair_i, touching,
                                                   acc, p, clock[BOX_Y], box_v_half, vel_pred, clock[BOX_V],
                                                   True, record, step, events, n_ev, error, n_touch,
                                                   friction, rotation, track, predict)
            else:
                status, n_ev = compute_forces(pos, vel, omega, force, torque, wall_zeta, wall_touch,
                                              nbr_start, nbr_j, nbr_zeta, nbr_touch, p,
                                              clock[BOX_Y], box_v_half, vel_pred, clock[BOX_V], True, record,
                                              step, events, n_ev, error, n_touch,
                                              friction, rotation, track, predict)
            counters[STEP] = step
            if status != DONE:
                return status, s + 1, n_ev, n_sup
            kinetic = 0.0
            moved2 = 0.0
            for i in range(np.uint64(n)):
                vel[i, 0] += half * force[i, 0] * inv_m
                vel[i, 1] += half * force[i, 1] * inv_m
                if rotation:
                    omega[i] += half * torque[i] * inv_i
                moved2 = max(moved2, _drift_moved2(pos, vel, force, ref_pos, i, dt, half, inv_m))
                # A disk cannot leave the box unnoticed: crossing a wall or the base first means
                # an overlap beyond max_overlap, which compute_forces reports.
                # One test of the sum instead of five: it is not finite when one of them is not
                # (inf - inf is nan); finite values overflow it only when one exceeds 1.8e308 / 5.
                if not math.isfinite(pos[i, 0] + pos[i, 1] + vel[i, 0] + vel[i, 1] + omega[i]):
                    error[0], error[1], error[2], error[3] = step, i, 0, 0.0
                    return ERR_NONFINITE, s + 1, n_ev, n_sup
                if track:
                    kinetic += mass * (vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1]) + inertia * omega[i] * omega[i]
            if track:
                n_sup, changed, stuck = update_supports(pos, vel, n_left, n_right, full_start, full_j,
                                                        clock[BOX_Y], clock[BOX_V], radius, width,
                                                        step, record, sup_events, n_sup, n_touch)
                counters[STUCK] += stuck
                if changed > 0 or box_is_moving(motion, clock[TIME]) or 0.5 * kinetic > ke_limit:
                    counters[UNCHANGED] = 0
                else:
                    counters[UNCHANGED] += 1
                if settle_steps > 0 and counters[UNCHANGED] >= settle_steps:
                    return SETTLED, s + 1, n_ev, n_sup
        return DONE, n_steps, n_ev, n_sup

    return run_steps


@kernel
def contact_table(pos, vel, omega, wall_zeta, nbr_start, nbr_j, nbr_zeta, p, box_y, box_v):
    """Every current contact as rows (i, j, overlap, zeta, F_n, F_t); j < 0 names a wall.

    Forces are those of the state as it is (full-step velocities), springs as last stored.
    """
    n = pos.shape[0]
    radius = p[RADIUS]
    diam = 2.0 * radius
    rows = []
    for i in range(n):
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            r2 = dx * dx + dy * dy
            if r2 < diam * diam:
                r = math.sqrt(r2)
                if r == 0.0:  # no normal; the kernels' error model would give nan, not an error
                    raise ValueError("two disks share a centre: their contact has no normal")
                nx = dx / r
                ny = dy / r
                vrx = vel[i, 0] - vel[j, 0]
                vry = vel[i, 1] - vel[j, 1]
                v_t = -vrx * ny + vry * nx - radius * (omega[i] + omega[j])
                f_n, f_t, zeta = contact_force(diam - r, vrx * nx + vry * ny, v_t, nbr_zeta[k], p, False, True)
                rows.append((float(i), float(j), diam - r, zeta, f_n, f_t))
        for w in range(WALLS):
            overlap, nx, ny = _wall_geometry(w, pos[i, 0], pos[i, 1], box_y, p[WIDTH], radius)
            if overlap > 0.0:
                vrx = vel[i, 0]
                vry = vel[i, 1] - box_v
                v_t = -vrx * ny + vry * nx - radius * omega[i]
                f_n, f_t, zeta = contact_force(overlap, vrx * nx + vry * ny, v_t, wall_zeta[i, w], p, False, True)
                rows.append((float(i), float(-1 - w), overlap, zeta, f_n, f_t))
    out = np.empty((len(rows), 6))
    for r in range(len(rows)):
        for c in range(6):
            out[r, c] = rows[r][c]
    return out
