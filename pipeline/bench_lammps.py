"""Peer comparison with LAMMPS on the paper's reference scene (`arches bench`).

LAMMPS is the usual tool for this kind of simulation, so it is the yardstick for two claims:
that arches is fast enough to be worth having, and that its contacts are no less accurate.
Both codes run the same scene from the same initial positions, velocities and spins, single
thread, at dt = 1e-4 with a Verlet skin of 0.2 d:

- particle-steps/s over the first N steps of the fall from the paper's random start, and over
  N steps of the dense settled bed (arches with support tracking and event logging on, its
  real workload, and also with both off), and their ratio arches / LAMMPS;
- the restitution coefficient and contact duration of head-on disk-disk and disk-wall
  collisions at relative speed 1, averaged over starts spread across one step, against the
  analytic linear spring-dashpot.

LAMMPS's gran/hooke/history and wall/gran are the same force law as sim/forces.py, except
that their dashpots are per unit reduced mass: the paper's gamma_n = 300 becomes 600 for a
disk pair (reduced mass m/2) and stays 300 against a wall (reduced mass m); gamma_s likewise.
Neither code clips the attractive part of the normal dashpot. The two differ where the
paper is silent: at the Coulomb cap LAMMPS rescales the tangential spring so that spring
plus dashpot sit on the cap, arches so that the spring alone does.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import sim
from pipeline.deposit import deposit
from sim import Scene, Simulation

# The body shared by every LAMMPS run; values come from the scene through -var.
_SETUP = """\
units lj
dimension 2
atom_style sphere
atom_modify map array
boundary f f p
comm_modify vel yes
read_data ${data}
# read_data turns the density into a mass by a rule that differs between versions and
# dimensions ((4/3) pi r^3 rho in 2D too, here); set the mass itself and print what LAMMPS holds.
set group all mass ${mass}
variable held equal mass(all)/count(all)
print "MASS ${held}"
pair_style gran/hooke/history ${kn} ${kt} ${gn_pair} ${gt_pair} ${mu} 1
pair_coeff * *
fix sides all wall/gran hooke/history ${kn} ${kt} ${gn_wall} ${gt_wall} ${mu} 1 xplane 0 ${width}
fix base all wall/gran hooke/history ${kn} ${kt} ${gn_wall} ${gt_wall} ${mu} 1 yplane 0 NULL
fix gravity all gravity ${g} vector 0 -1 0
fix move all nve/sphere disc
# Last, so that it removes the z components of every force above.
fix plane all enforce2d
neighbor ${skin} bin
neigh_modify delay 0 every 1 check yes
timestep ${dt}
thermo 0
"""

_TIMED = _SETUP + """\
run ${steps}
write_dump all custom final.txt id y modify format float %.17g
"""

# Contact steps are counted per disk: pair contacts by contact/atom, wall contacts by the
# disk's own overlap with the left wall, averaged over the run by ave/atom.
_COLLISIONS = _SETUP + """\
compute touching all contact/atom
variable on_wall atom x<${radius}
fix counts all ave/atom 1 ${steps} ${steps} c_touching v_on_wall
# A dump, not write_dump: only a dump every ${steps} steps may read the averages.
dump final all custom ${steps} final.txt id vx f_counts[1] f_counts[2]
dump_modify final format float %.17g
run ${steps}
"""

PHASES = 8  # collision starts spread over one step, as in tests/test_collisions.py
ROUNDS = 3
BOX_TOP = 200.0  # LAMMPS needs a closed box; the bed never gets near this height


class LammpsFailed(RuntimeError):
    pass


def bench_lammps(quick: bool = False) -> None:
    """Print the LAMMPS comparison as GitHub Markdown."""
    print("### Peer comparison: LAMMPS")
    print()
    lmp = _find_lammps()
    if lmp is None:
        return
    scene = Scene()
    steps = 5000 if quick else 20000
    fall = Simulation.random(scene)
    bed = Simulation.random(scene)
    deposit(bed)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            version, mass = _lammps_identity(lmp, Path(tmp), scene)
            rates, heights = _throughput(lmp, Path(tmp), scene, fall, bed, steps)
            collisions = {wall: _lammps_collisions(lmp, Path(tmp), scene, wall) for wall in (False, True)}
    except LammpsFailed as exc:
        print(f"LAMMPS failed: {exc}")
        return
    _print_throughput(f"{version} (`{lmp}`), mass per disk as LAMMPS reports it: {mass:g}",
                      scene, steps, rates, heights)
    _print_collisions(scene, collisions)


# -- finding or installing LAMMPS --

def _find_lammps() -> str | None:
    found = _which_lammps()
    if found:
        return found
    if not _can_apt():
        print("LAMMPS is not installed: install it (Debian/Ubuntu: `sudo apt-get install lammps`; "
              "conda: `conda install -c conda-forge lammps`) and run again.")
        return None
    print("LAMMPS is not installed; installing it with `apt-get install -y lammps`.", flush=True)
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    install = ["apt-get", "install", "-y", "-q", "lammps"]
    done = subprocess.run(install, check=False, env=env, capture_output=True, text=True)
    if done.returncode != 0:  # a fresh container has no package lists yet
        subprocess.run(["apt-get", "update", "-q"], check=False, env=env, capture_output=True)
        done = subprocess.run(install, check=False, env=env, capture_output=True, text=True)
    found = _which_lammps()
    if found is None:
        print(f"installing LAMMPS failed: {_tail(done.stdout + done.stderr)}")
    return found


def _which_lammps() -> str | None:
    # Debian and conda install lmp; hand builds and older packages name it after the machine file.
    names = ("lmp", "lmp_serial", "lmp_mpi", "lmp_stable", "lammps")
    return next((path for path in map(shutil.which, names) if path), None)


def _can_apt() -> bool:
    return hasattr(os, "geteuid") and os.geteuid() == 0 and shutil.which("apt-get") is not None


# -- running LAMMPS --

def _run_lammps(lmp: str, folder: Path, script: str, variables: dict) -> str:
    """Run one input in folder, serial and single-threaded; return its screen output."""
    (folder / "in.lammps").write_text(script)
    command = [lmp, "-nocite", "-log", "none", "-in", "in.lammps"]
    for name, value in variables.items():
        command += ["-var", name, str(value)]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    try:
        done = subprocess.run(command, check=False, cwd=folder, env=env, capture_output=True, text=True, timeout=600)
    except subprocess.TimeoutExpired:
        raise LammpsFailed(f"{' '.join(command)} did not finish within 600 s") from None
    output = done.stdout + done.stderr
    if done.returncode != 0 or "Loop time" not in output:
        raise LammpsFailed(f"exit code {done.returncode}: {_tail(output)}")
    return output


def _tail(text: str, lines: int = 4) -> str:
    return " | ".join(line.strip() for line in text.strip().splitlines()[-lines:])


def _lammps_identity(lmp: str, folder: Path, scene: Scene) -> tuple[str, float]:
    """LAMMPS's version line and the mass it gives a disk of the scene (a 0-step run)."""
    _write_data(folder / "one.data", scene, np.array([[1.0, 1.0]]), np.zeros((1, 2)), np.zeros(1))
    output = _run_lammps(lmp, folder, _TIMED, _variables(scene, "one.data", 0))
    version = next(line.strip() for line in output.splitlines() if line.startswith("LAMMPS ("))
    mass = float(re.search(r"^MASS (\S+)", output, re.MULTILINE).group(1))
    if abs(mass / scene.mass - 1) > 1e-12:
        raise LammpsFailed(f"it gave a disk the mass {mass}, the scene's is {scene.mass}")
    return version, mass


def _variables(scene: Scene, data: str, steps: int) -> dict:
    pair, wall = 0.5 * scene.mass, scene.mass  # reduced masses, see the module docstring
    return {"data": data, "steps": steps, "mass": scene.mass, "kn": scene.k_n, "kt": scene.k_s, "mu": scene.mu,
            "gn_pair": scene.gamma_n / pair, "gt_pair": scene.gamma_s / pair,
            "gn_wall": scene.gamma_n / wall, "gt_wall": scene.gamma_s / wall, "width": scene.box_width,
            "g": scene.gravity, "skin": scene.skin, "dt": scene.dt, "radius": scene.radius}


def _write_data(path: Path, scene: Scene, positions, velocities, spins) -> None:
    """A LAMMPS data file (atom_style sphere: id type diameter density x y z) of the disks.

    The density column is a placeholder: the input sets the mass after reading.
    """
    margin = scene.diameter  # disks overlap the walls; keep their centres well inside the box
    lines = ["arches reference scene", "", f"{len(positions)} atoms", "1 atom types", "",
             f"{-margin} {scene.box_width + margin} xlo xhi", f"{-margin} {BOX_TOP} ylo yhi",
             "-0.5 0.5 zlo zhi", "", "Atoms # sphere", ""]
    lines += [f"{i + 1} 1 {scene.diameter!r} 1.0 {x!r} {y!r} 0.0"
              for i, (x, y) in enumerate(np.asarray(positions).tolist())]
    lines += ["", "Velocities", ""]
    lines += [f"{i + 1} {vx!r} {vy!r} 0.0 0.0 0.0 {w!r}"
              for i, ((vx, vy), w) in enumerate(zip(np.asarray(velocities).tolist(), np.asarray(spins).tolist()))]
    path.write_text("\n".join(lines) + "\n")


def _dump(folder: Path) -> np.ndarray:
    """The last frame of the custom dump final.txt, ordered by atom id."""
    frame = (folder / "final.txt").read_text().rsplit("ITEM: ATOMS", 1)[1].split("\n", 1)[1]
    rows = np.loadtxt(frame.splitlines(), ndmin=2)
    return rows[np.argsort(rows[:, 0])]


# -- throughput --

def _throughput(lmp: str, folder: Path, scene: Scene, fall: Simulation, bed: Simulation, steps: int):
    """Best particle-steps/s per phase and code, and the mean disk height after each run."""
    n = scene.n_particles
    starts = {"falling": fall, "dense": bed}
    for phase, start in starts.items():
        _write_data(folder / f"{phase}.data", scene, start.positions, start.velocities, start.spins)
    variants = {"supports and events": True, "plain": False}
    for on in variants.values():  # compile (or load from the cache) before timing
        Simulation.from_checkpoint(scene, fall.checkpoint(), supports=on, events=on).run(10)
    rates = {(phase, code): 0.0 for phase in starts for code in ("LAMMPS", *variants)}
    heights = {}
    # Rounds interleave the codes, so that a slow spell of the shared machine hits all alike.
    for _ in range(ROUNDS):
        for phase, start in starts.items():
            output = _run_lammps(lmp, folder, _TIMED, _variables(scene, f"{phase}.data", steps))
            # CPU seconds, not wall: on a shared machine the wall clock also counts the time the
            # process waited for a core. LAMMPS reports its loop's wall time and CPU share.
            loop = float(re.search(r"Loop time of (\S+) on 1 procs", output).group(1))
            share = float(re.search(r"([\d.]+)% CPU use", output).group(1)) / 100.0
            rates[phase, "LAMMPS"] = max(rates[phase, "LAMMPS"], n * steps / (loop * share))
            heights[phase, "LAMMPS"] = _dump(folder)[:, 1].mean()
            for name, on in variants.items():
                s = Simulation.from_checkpoint(scene, start.checkpoint(), supports=on, events=on)
                t0 = time.process_time()
                s.run(steps)
                rates[phase, name] = max(rates[phase, name], n * steps / (time.process_time() - t0))
                s.take_events()
                heights[phase, name] = s.positions[:, 1].mean()
    return rates, heights


def _print_throughput(lammps: str, scene: Scene, steps: int, rates: dict, heights: dict) -> None:
    print(f"{lammps}; one process, OMP_NUM_THREADS=1, against arches on a single thread.")
    print(f"Reference scene, {scene.n_particles} disks, the same initial positions, velocities and spins "
          f"in both; dt = {scene.dt:g}, skin {scene.skin} d (LAMMPS `neighbor {scene.skin} bin`, "
          f"`neigh_modify delay 0 every 1 check yes`); best of {ROUNDS} interleaved runs of {steps} steps, "
          f"in CPU seconds (LAMMPS: its loop time times its CPU share). "
          f"LAMMPS dashpots per unit reduced mass: gamma_n {scene.gamma_n / (0.5 * scene.mass):g} "
          f"and gamma_t {scene.gamma_s / (0.5 * scene.mass):g} for pairs, "
          f"{scene.gamma_n / scene.mass:g} and {scene.gamma_s / scene.mass:g} for walls. "
          f"The dense bed starts LAMMPS without tangential spring history (a data file cannot carry it), "
          f"arches from the settled bed's checkpoint.")
    print()
    print("| phase | LAMMPS, M particle-steps/s | arches, supports + events | ratio | arches, plain | ratio "
          "| mean height after, LAMMPS / arches (d) |")
    print("|---|---|---|---|---|---|---|")
    labels = {"falling": f"falling (the first {steps} steps)", "dense": "dense settled bed"}
    for phase, label in labels.items():
        lammps, full, plain = (rates[phase, code] for code in ("LAMMPS", "supports and events", "plain"))
        print(f"| {label} | {lammps / 1e6:.2f} | {full / 1e6:.2f} | {full / lammps:.2f}x | {plain / 1e6:.2f} | "
              f"{plain / lammps:.2f}x | {heights[phase, 'LAMMPS']:.4f} / {heights[phase, 'supports and events']:.4f} |")
    ratio = rates["dense", "supports and events"] / rates["dense", "LAMMPS"]
    print()
    print(f"Target, arches at least 2x LAMMPS on the dense bed with supports and events on: "
          f"{'met' if ratio >= 2 else 'NOT met'} ({ratio:.2f}x).")


# -- restitution --

def _lammps_collisions(lmp: str, folder: Path, scene: Scene, wall: bool) -> tuple[float, float]:
    """Relative mean errors of e_n and of the contact duration of LAMMPS's head-on collisions.

    The PHASES collisions run at once, one row each, far enough apart not to meet; the starts
    are those of tests/test_collisions.py.
    """
    free = scene.replace(gravity=0.0)
    shifts = np.arange(PHASES) / PHASES * scene.dt * 0.5
    rows = 5.0 + 2.0 * scene.diameter * np.arange(PHASES)
    if wall:
        positions = np.column_stack([1.0 - 2 * shifts, rows])
        velocities = np.tile([-1.0, 0.0], (PHASES, 1))
    else:
        positions = np.vstack([np.column_stack([9.0 + shifts, rows]), np.column_stack([11.0 - shifts, rows])])
        velocities = np.repeat([[0.5, 0.0], [-0.5, 0.0]], PHASES, axis=0)
    _write_data(folder / "collisions.data", free, positions, velocities, np.zeros(len(positions)))
    steps = round(1.5 / scene.dt)
    _run_lammps(lmp, folder, _COLLISIONS, _variables(free, "collisions.data", steps))
    _, vx, pair_steps, wall_steps = _dump(folder).T
    if wall:
        e, contact_steps = vx, wall_steps * steps
    else:
        e, contact_steps = vx[PHASES:] - vx[:PHASES], pair_steps[:PHASES] * steps
    reduced = scene.mass if wall else 0.5 * scene.mass
    e_exact, tc_exact = sim.restitution(scene, reduced), sim.contact_duration(scene, reduced)
    return abs(e.mean() / e_exact - 1), abs((contact_steps * scene.dt).mean() / tc_exact - 1)


def _print_collisions(scene: Scene, lammps: dict) -> None:
    from pipeline.accuracy import restitution_error

    ours = {wall: restitution_error(scene, wall) for wall in (False, True)}
    exact = {wall: (sim.restitution(scene, m), sim.contact_duration(scene, m))
             for wall, m in ((False, 0.5 * scene.mass), (True, scene.mass))}
    print()
    print(f"Head-on collisions at relative speed 1, dt = {scene.dt:g}, mean of {PHASES} starts spread over "
          f"one step, against the analytic spring-dashpot: disk-disk e_n = {exact[False][0]:.4f}, "
          f"t_c = {exact[False][1]:.5f}; disk-wall e_n = {exact[True][0]:.4f}, t_c = {exact[True][1]:.5f}.")
    print()
    print("| code | disk-disk e_n error | disk-disk t_c error | disk-wall e_n error | disk-wall t_c error |")
    print("|---|---|---|---|---|")
    for code, errors in (("LAMMPS", lammps), ("arches", ours)):
        cells = " | ".join(f"{100 * errors[wall][k]:.2f}%" for wall in (False, True) for k in (0, 1))
        print(f"| {code} | {cells} |")
