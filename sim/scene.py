"""The scene: disks, box and force law, as a frozen dataclass loaded from TOML (paper Sec. IV).

Units are the paper's: diameter d, mass m and gravity g are the units of length, mass and
acceleration, time is in sqrt(d/g). Everything is validated once, in `Scene.__post_init__`,
so every later stage may assume a physical scene.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

from sim.config import from_table, plain_numbers, read_toml
from sim.errors import ConfigError

# Random sequential addition of disks jams near an area fraction of 0.547 in 2D; asking for
# more than this share of the fill region would make the placement loop crawl or never end.
MAX_FILL_FRACTION = 0.5

# Bounds that keep a typo from reaching the allocator: about 600 bytes per disk (the growth
# benchmark) puts 10^7 disks at 6 GB; seeds end up in int64 table columns.
MAX_PARTICLES = 10_000_000
MAX_SEED = 2**63 - 1
# The placement grids the fill region in cells of one d^2, 64 bytes each (sim.placement):
# 10^8 d^2 is 6.4 GB, about six times the area MAX_PARTICLES disks need at MAX_FILL_FRACTION.
MAX_FILL_AREA = 1e8

# A contact must be resolved by at least this many steps: at 10 steps per contact the
# restitution coefficient is still within a few percent (see tests/test_collisions.py);
# below it the Verlet step stops following the spring at all.
MIN_STEPS_PER_CONTACT = 10

DASHPOT_VELOCITIES = ("predicted", "half_step")
# Fraction of the dashpots' linear stability limit that dt may use (see max_stable_dt).
DASHPOT_MARGIN = 0.8


@dataclass(frozen=True)
class Scene:
    """The paper's reference scene by default: 512 disks in a box 13.91 d wide (Sec. IV)."""

    n_particles: int = 512
    box_width: float = 13.91
    diameter: float = 1.0
    mass: float = 1.0
    gravity: float = 1.0
    tilt_degrees: float = 0.0  # gravity turned towards +x by this angle; 0 is the paper's scene
    mu: float = 0.5
    k_n: float = 1.0e5
    gamma_n: float = 300.0
    k_s: float | None = None  # None: the paper's (2/7) k_n
    gamma_s: float = 200.0
    rotation: bool = True  # False: disks never spin (infinite moment of inertia)
    # "predicted": normal dashpots see the velocity predicted at the step (second order,
    # sim/step.py); "half_step": the half-step velocity, as LAMMPS (-7% of e_n at dt = 1e-4).
    dashpot_velocity: str = "predicted"
    dt: float = 1.0e-4
    fill_height: float = 100.0  # initial centres lie between the base and this height
    velocity_std: float = 1.0  # Gaussian initial velocities, per component, in sqrt(g d)
    skin: float = 0.2  # Verlet-list skin in d: 0.1 to 0.5 run within 2% of it (`arches bench --only sim`)
    max_overlap: float = 0.1  # stop when an overlap exceeds this fraction of d
    seed: int = 1

    def __post_init__(self) -> None:
        plain_numbers(self)
        if self.k_s is None:
            object.__setattr__(self, "k_s", _default_k_s(self.k_n))
        try:
            _validate(self)
        except ArithmeticError as exc:  # values whose products under- or overflow, e.g. d = 1e-200
            raise ConfigError(f"scene values out of range: {exc}") from None

    @property
    def radius(self) -> float:
        return 0.5 * self.diameter

    @property
    def inertia(self) -> float:
        return disk_inertia(self.mass, self.diameter)

    def replace(self, **changes) -> "Scene":
        """A copy with these fields changed; a k_s that was the default (2/7) k_n follows a new k_n."""
        if "k_n" in changes and "k_s" not in changes and self.k_s == _default_k_s(self.k_n):
            changes["k_s"] = None
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def disk_inertia(mass: float, diameter: float) -> float:
    """Moment of inertia of a uniform disk, m d^2 / 8."""
    return mass * diameter**2 / 8.0


def _default_k_s(k_n):
    return 2.0 / 7.0 * k_n


_POSITIVE = ("box_width", "diameter", "mass", "k_n", "dt", "fill_height", "skin", "max_overlap")
_NON_NEGATIVE = ("gravity", "mu", "gamma_n", "k_s", "gamma_s", "velocity_std")


def _validate(scene: Scene) -> None:
    for name in _POSITIVE + _NON_NEGATIVE + ("tilt_degrees",):
        value = getattr(scene, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"scene.{name} must be a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"scene.{name} must be finite, got {value!r}")
    for name in _POSITIVE:
        if getattr(scene, name) <= 0:
            raise ConfigError(f"scene.{name} must be positive, got {getattr(scene, name)!r}")
    for name in _NON_NEGATIVE:
        if getattr(scene, name) < 0:
            raise ConfigError(f"scene.{name} must not be negative, got {getattr(scene, name)!r}")
    if not isinstance(scene.rotation, bool):
        raise ConfigError(f"scene.rotation must be true or false, got {scene.rotation!r}")
    if scene.dashpot_velocity not in DASHPOT_VELOCITIES:
        raise ConfigError(f"scene.dashpot_velocity must be one of {', '.join(map(repr, DASHPOT_VELOCITIES))}, "
                          f"got {scene.dashpot_velocity!r}")
    for name in ("n_particles", "seed"):
        value = getattr(scene, name)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"scene.{name} must be an integer, got {value!r}")
    if scene.n_particles <= 0:
        raise ConfigError(f"scene.n_particles must be positive, got {scene.n_particles}")
    if scene.n_particles > MAX_PARTICLES:
        raise ConfigError(f"scene.n_particles = {scene.n_particles:,} is more than {MAX_PARTICLES:,} disks")
    if scene.seed < 0:
        raise ConfigError(f"scene.seed must not be negative, got {scene.seed}")
    if scene.seed > MAX_SEED:
        raise ConfigError(f"scene.seed must be below 2^63, got {scene.seed}")
    if not -90.0 <= scene.tilt_degrees <= 90.0:
        raise ConfigError(f"scene.tilt_degrees must lie in [-90, 90], got {scene.tilt_degrees}")
    if scene.box_width <= scene.diameter:
        raise ConfigError(
            f"scene.box_width = {scene.box_width} d leaves no room for a disk of diameter {scene.diameter}"
        )
    if scene.fill_height <= scene.diameter:
        raise ConfigError(f"scene.fill_height = {scene.fill_height} is lower than one disk")
    if scene.max_overlap >= 0.5:
        raise ConfigError(f"scene.max_overlap = {scene.max_overlap} d is not a small overlap (use < 0.5)")
    cells = (scene.box_width / scene.diameter) * (scene.fill_height / scene.diameter)
    if cells > MAX_FILL_AREA:
        raise ConfigError(f"the fill region scene.box_width x scene.fill_height = {scene.box_width:g} x "
                          f"{scene.fill_height:g} is {cells:.3g} d^2 for d = scene.diameter = {scene.diameter:g}: "
                          f"more than {MAX_FILL_AREA:.0e}")
    fill_area = (scene.box_width - scene.diameter) * (scene.fill_height - scene.diameter) + 1e-300
    fraction = scene.n_particles * math.pi * scene.radius**2 / fill_area
    if fraction > MAX_FILL_FRACTION:
        capacity = int(MAX_FILL_FRACTION * fill_area / (math.pi * scene.radius**2))
        raise ConfigError(
            f"scene.n_particles = {scene.n_particles} do not fit the fill region "
            f"{scene.box_width} x {scene.fill_height} d at random (at most {capacity}; "
            f"raise scene.fill_height)"
        )
    _check_time_step(scene)


def contact_duration(scene: Scene, reduced_mass: float) -> float:
    """Duration pi / omega of a linear spring-dashpot contact (inf when overdamped)."""
    omega0_sq = scene.k_n / reduced_mass
    beta = scene.gamma_n / (2.0 * reduced_mass)
    if beta * beta >= omega0_sq:
        return math.inf
    return math.pi / math.sqrt(omega0_sq - beta * beta)


def restitution(scene: Scene, reduced_mass: float) -> float:
    """Normal restitution exp(-beta t_c) of the linear spring-dashpot (0 when overdamped)."""
    t_c = contact_duration(scene, reduced_mass)
    return 0.0 if math.isinf(t_c) else math.exp(-scene.gamma_n / (2.0 * reduced_mass) * t_c)


def max_stable_dt(scene: Scene) -> float:
    """Largest dt that resolves every contact (MIN_STEPS_PER_CONTACT steps per contact time)
    and keeps the explicit dashpots stable in the densest bed, with DASHPOT_MARGIN."""
    m = scene.mass
    disk_disk = 0.5 * m
    # Tangential compliance of two disks includes their rotation: 1/m + 1/m + R^2/I + R^2/I.
    tangential = 1.0 / (2.0 / m + 2.0 * scene.radius**2 / scene.inertia)
    # The undamped half period pi sqrt(m_red / k) bounds every contact's duration from below.
    limits = [math.pi * math.sqrt(disk_disk / scene.k_n) / MIN_STEPS_PER_CONTACT]
    if scene.k_s > 0:
        limits.append(math.pi * math.sqrt(tangential / scene.k_s) / MIN_STEPS_PER_CONTACT)
    # A disk feels all its dashpots at once: the fastest damping modes are those of the densest
    # contact network, the triangular crystal. Eigenvalues of M^-1 D for a 12 x 12 patch
    # (computed in tests/test_validation.py): the normal dashpots' fastest rate is 2.94 times
    # one disk-disk contact's, the tangential ones' (all disks spinning alike) 3.94 times; the
    # infinite crystal's are 3 and 4.
    normal_rate = 3.0 * scene.gamma_n / disk_disk
    tangential_rate = 4.0 * scene.gamma_s / tangential
    # A dashpot that sees the half-step velocity is stable while rate dt < 2; the predicted
    # normal one (sim/step.py) while rate dt < 1. Both are lower bounds of the real limit when
    # the modes mix (a mixed mode measured up to 5% faster than either): hence the margin.
    normal_limit = (1.0 if scene.dashpot_velocity == "predicted" else 2.0) / normal_rate if normal_rate > 0 else math.inf
    tangential_limit = 2.0 / tangential_rate if tangential_rate > 0 else math.inf
    limits.append(DASHPOT_MARGIN * min(normal_limit, tangential_limit))
    return min(limits)


def _check_time_step(scene: Scene) -> None:
    limit = max_stable_dt(scene)
    if scene.dt > limit:
        t_c = contact_duration(scene, 0.5 * scene.mass)
        tc_text = "overdamped" if math.isinf(t_c) else f"{t_c:.4g}"
        raise ConfigError(
            f"scene.dt = {scene.dt:g} is beyond the stability limit {limit:.3g} (disk-disk contact time "
            f"{tc_text} needs {MIN_STEPS_PER_CONTACT} steps; the dashpots of a dense bed must stay stable): "
            f"use dt <= {limit:.3g}"
        )


def scene_from_dict(data: dict, where: str = "scene") -> Scene:
    """Build a Scene from a TOML table; unknown keys are an error, not a silent default."""
    return from_table(Scene, data, where)


def load_scene(path: str | Path) -> Scene:
    """Read a scene from a TOML file with a [scene] table (or the keys at top level)."""
    return scene_of_file(read_toml(path), str(path))


def scene_of_file(data: dict, where: str) -> Scene:
    """The scene of a scene file's parsed TOML: its [scene] table, or the keys at top level."""
    if "scene" in data:
        extra = sorted(set(data) - {"scene"})
        if extra:
            raise ConfigError(f"unknown table or key {extra[0]!r} in {where} (known: scene)")
        return scene_from_dict(data["scene"], f"[scene] of {where}")
    return scene_from_dict(data, where)


REFERENCE = Scene()
