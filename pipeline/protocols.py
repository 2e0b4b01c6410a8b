"""Experiment protocols of the paper (Sec. IV): deposit, annealing ramps, constant-Gamma runs.

Kinds: "deposit" (the initial deposit only), "taps" (the deposit, then constant_taps taps at
each Gamma of constant_gammas in turn) and "annealing" (below).

An experiment is a scene and a protocol, read from TOML ([scene] and [protocol] tables) or a
preset (pipeline/presets/*.toml), validated once here. It expands into beds: one annealing bed
per seed, and for each of those one constant-Gamma run per Gamma in `constant_gammas`, which
starts from the configuration its parent reached at that Gamma on the reversible (decreasing)
ramp.

Annealing (the paper's "tapping ramp"): Gamma = k DeltaGamma for k = 1 .. K (K DeltaGamma
<= Gamma_max), then k = K-1 .. 1 back down, then up again, `cycles` times up and down. The
first increasing ramp is the irreversible branch, every later ramp the reversible one.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from sim import ConfigError, Scene, SineTap
from sim.config import from_table, plain_numbers, read_toml
from sim.scene import MAX_SEED, scene_from_dict
from sim.simulation import SETTLE_KE, SETTLE_STEPS

PRESETS = ("quick", "figures", "paper", "fast")
KINDS = ("deposit", "taps", "annealing")
# A bed's schedule is a list in memory and its taps take seconds each: 10^6 taps is months of
# one core, so more is a typo (a delta_gamma of 1e-300, say), not an experiment.
MAX_TAPS = 1_000_000
MAX_BEDS = 10_000
MAX_COUNT = 10**12  # any protocol integer (steps included): far beyond use, well inside int64


@dataclass(frozen=True)
class Protocol:
    """What every bed of an experiment goes through; defaults are the paper's."""

    kind: str = "annealing"
    beds: int = 1
    delta_gamma: float = 0.0134
    gamma_max: float = 6.41
    cycles: int = 1
    constant_gammas: tuple[float, ...] = (0.71, 4.99)
    constant_taps: int = 1000
    settle_steps: int = SETTLE_STEPS
    settle_ke: float = SETTLE_KE
    max_tap_steps: int = 3_000_000
    frames_every: int = 0
    omega: float = 2.0

    def __post_init__(self):
        plain_numbers(self)
        gammas = self.constant_gammas
        if hasattr(gammas, "tolist") and not isinstance(gammas, str):  # a numpy array of Gammas
            gammas = gammas.tolist()
        if not isinstance(gammas, (list, tuple)) or any(isinstance(g, bool) or not isinstance(g, (int, float))
                                                         for g in gammas):
            raise ConfigError(f"protocol.constant_gammas must be a list of numbers, got {gammas!r}")
        object.__setattr__(self, "constant_gammas", tuple(float(g) for g in gammas))
        _validate(self)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["constant_gammas"] = list(self.constant_gammas)
        return d


def _validate(p: Protocol) -> None:
    if p.kind not in KINDS:
        raise ConfigError(f"protocol.kind must be one of {', '.join(KINDS)}, got {p.kind!r}")
    for name in ("beds", "cycles", "constant_taps", "settle_steps", "max_tap_steps", "frames_every"):
        value = getattr(p, name)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"protocol.{name} must be an integer, got {value!r}")
        if value > MAX_COUNT:  # before any arithmetic: TOML integers have no size limit in Python
            raise ConfigError(f"protocol.{name} is too large (at most {MAX_COUNT:,})")
    for name in ("delta_gamma", "gamma_max", "settle_ke", "omega"):
        value = getattr(p, name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"protocol.{name} must be a finite number, got {value!r}")
    if p.beds < 1:
        raise ConfigError(f"protocol.beds must be at least 1, got {p.beds}")
    if p.beds > MAX_BEDS:
        raise ConfigError(f"protocol.beds = {p.beds:,} is more than {MAX_BEDS:,}")
    for g in p.constant_gammas:
        if not (math.isfinite(g) and g > 0):
            raise ConfigError(f"protocol.constant_gammas holds {g}: each Gamma must be a positive finite number")
    for name in ("settle_steps", "max_tap_steps", "omega", "settle_ke"):
        if getattr(p, name) <= 0:
            raise ConfigError(f"protocol.{name} must be positive, got {getattr(p, name)!r}")
    if p.frames_every < 0:
        raise ConfigError(f"protocol.frames_every must not be negative, got {p.frames_every}")
    if p.kind == "taps":
        if p.constant_taps < 1:
            raise ConfigError(f"protocol.constant_taps must be at least 1, got {p.constant_taps}")
        if not p.constant_gammas:
            raise ConfigError("protocol.constant_gammas must hold at least one Gamma")
    if p.kind == "annealing":
        if p.delta_gamma <= 0:
            raise ConfigError(f"protocol.delta_gamma must be positive, got {p.delta_gamma}")
        if p.gamma_max <= 0:
            raise ConfigError(f"protocol.gamma_max must be positive, got {p.gamma_max}")
        if p.delta_gamma > p.gamma_max:
            raise ConfigError(f"protocol.delta_gamma = {p.delta_gamma} is larger than protocol.gamma_max = {p.gamma_max}: "
                              "the ramp would have no tap")
        if p.cycles < 1:
            raise ConfigError(f"protocol.cycles must be at least 1, got {p.cycles}")
        if p.constant_gammas and p.constant_taps < 1:
            raise ConfigError(f"protocol.constant_taps must be at least 1 when constant_gammas are given, "
                              f"got {p.constant_taps}")
        for g in p.constant_gammas:
            if g > p.gamma_max:  # (positive and finite: checked above)
                raise ConfigError(f"protocol.constant_gammas holds {g}: each must lie in (0, gamma_max = {p.gamma_max}]")
    if p.kind != "deposit" and _taps_per_bed(p) > MAX_TAPS:
        raise ConfigError(f"protocol asks for more than {MAX_TAPS:,} taps of one bed "
                          "(check constant_taps, cycles and gamma_max / delta_gamma)")
    # Each tap is SineTap.from_gamma(Gamma, omega), as pipeline.record makes it: its amplitude
    # Gamma / omega^2 and its half period pi / omega must be ordinary numbers.
    for g in _tap_gammas(p):
        try:
            tap = SineTap.from_gamma(g, 0.0, p.omega)
            amplitude, ok = tap.amplitude, 0 < tap.amplitude < math.inf and 0 < tap.t_end < math.inf
        except (OverflowError, ZeroDivisionError, ValueError):  # ValueError: SineTap refuses it
            amplitude, ok = (math.inf if p.omega < 1 else 0.0), False
        if not ok:
            raise ConfigError(f"protocol.omega = {p.omega!r} makes a tap of Gamma {g:g} move the box by "
                              f"{amplitude:g} d: use an omega near the paper's 2")


def _tap_gammas(p: Protocol) -> tuple[float, ...]:
    """The Gammas that bound the protocol's taps: the ramp's smallest and largest, and each
    constant run's (none for a deposit)."""
    if p.kind == "deposit":
        return ()
    return ((p.delta_gamma, p.gamma_max) if p.kind == "annealing" else ()) + p.constant_gammas


def _taps_per_bed(p: Protocol) -> int:
    """The most taps any one bed of p runs: its ramps or taps, or one constant run."""
    if p.kind == "taps":
        return len(p.constant_gammas) * p.constant_taps
    ramps = p.cycles * (2 * (p.gamma_max / p.delta_gamma) - 1)  # float: a tiny delta_gamma must not hang
    return int(min(max(ramps, p.constant_taps if p.constant_gammas else 0), 10 * MAX_TAPS))


@dataclass(frozen=True)
class TapSpec:
    """One saved configuration of a bed: tap 0 is the deposit (or a constant run's start)."""

    tap: int
    phase: str  # deposit / up / down / start / constant
    cycle: int
    branch: str  # deposit / irreversible / reversible / constant
    gamma: float


def ramp_steps(p: Protocol) -> int:
    """K: the number of taps of an increasing ramp (K DeltaGamma <= Gamma_max)."""
    return int(math.floor(p.gamma_max / p.delta_gamma + 1e-9))


def annealing_schedule(p: Protocol) -> list[TapSpec]:
    """A bed's saved configurations: the deposit, then its taps (ramps, or constant taps)."""
    out = [TapSpec(0, "deposit", 0, "deposit", 0.0)]
    if p.kind == "deposit":
        return out
    if p.kind == "taps":
        for g in p.constant_gammas:
            out += [TapSpec(len(out) + k, "constant", 0, "constant", g) for k in range(p.constant_taps)]
        return out
    k_max = ramp_steps(p)
    for cycle in range(1, p.cycles + 1):
        for k in range(1, k_max + 1):
            out.append(TapSpec(len(out), "up", cycle, "irreversible" if cycle == 1 else "reversible",
                               k * p.delta_gamma))
        for k in range(k_max - 1, 0, -1):
            out.append(TapSpec(len(out), "down", cycle, "reversible", k * p.delta_gamma))
    return out


def branch_tap(p: Protocol, gamma: float) -> TapSpec:
    """The tap of the first decreasing ramp whose Gamma is nearest `gamma` (ties: the later)."""
    down = [t for t in annealing_schedule(p) if t.phase == "down" and t.cycle == 1]
    if not down:  # a ramp of one tap has no way down; start from its top
        down = [t for t in annealing_schedule(p) if t.phase == "up"]
    return min(reversed(down), key=lambda t: abs(t.gamma - gamma))


def constant_schedule(p: Protocol, gamma: float) -> list[TapSpec]:
    """A constant run: its starting configuration (tap 0), then constant_taps taps at gamma."""
    return [TapSpec(0, "start", 0, "constant", gamma)] + [
        TapSpec(k, "constant", 0, "constant", gamma) for k in range(1, p.constant_taps + 1)]


@dataclass(frozen=True)
class Experiment:
    scene: Scene
    protocol: Protocol
    name: str = "experiment"

    def __post_init__(self):
        scene, p = self.scene, self.protocol
        if scene.seed + p.beds - 1 > MAX_SEED:
            raise ConfigError(f"the beds' seeds {scene.seed} .. {scene.seed + p.beds - 1} "
                              "do not fit in 0 .. 2^63 - 1")
        if scene.gravity <= 0.0:
            raise ConfigError(f"scene.gravity = {scene.gravity:g}: an experiment needs weight, without it no "
                              "deposit or tap ever settles (each would run to max_tap_steps)")
        if scene.tilt_degrees != 0.0:
            raise ConfigError(f"scene.tilt_degrees = {scene.tilt_degrees:g}: an experiment's supports, arches and "
                              "phi band are measured along the box's vertical, not along gravity, so a tilted bed's "
                              "would mean nothing (tilt is for single-scene tests of rolling and sliding)")
        # At its fastest the base moves Gamma / omega per unit time; a step that moves it by
        # max_overlap or more drives any disk it meets beyond the overlap limit at once, so the
        # run would stop in its first tap with an overlap error.
        for g in _tap_gammas(p):
            shift = SineTap.from_gamma(g, 0.0, p.omega).amplitude * p.omega * scene.dt
            if shift >= scene.max_overlap * scene.diameter:
                raise ConfigError(f"a tap of Gamma {g:g} moves the base {shift / scene.diameter:.3g} d in one step "
                                  f"of dt = {scene.dt:g} at its fastest, at least scene.max_overlap = "
                                  f"{scene.max_overlap:g} d: the first disk it meets would overlap beyond the "
                                  f"limit (Gamma below {scene.max_overlap * scene.diameter * p.omega / scene.dt:.3g} "
                                  "at this dt and omega)")

    def to_dict(self) -> dict:
        return {"name": self.name, "scene": self.scene.to_dict(), "protocol": self.protocol.to_dict()}


def experiment_from_dict(data: dict, where: str, name: str) -> Experiment:
    unknown = sorted(set(data) - {"scene", "protocol", "name"})
    if unknown:
        raise ConfigError(f"unknown table or key {unknown[0]!r} in {where} (known: name, protocol, scene)")
    scene = scene_from_dict(data.get("scene", {}), f"[scene] of {where}")
    # A file without [protocol] describes one deposit, not the paper's hours-long annealing.
    table = data.get("protocol", {"kind": "deposit", "constant_gammas": []})
    protocol = from_table(Protocol, table, f"[protocol] of {where}")
    return Experiment(scene, protocol, str(data.get("name", name)))


def load_experiment(path: str | Path) -> Experiment:
    path = Path(path)
    data = read_toml(path)
    if data and not {"scene", "protocol", "name"} & set(data):
        data = {"scene": data}  # a scene file (keys at top level), read as `arches deposit` reads it
    experiment = experiment_from_dict(data, str(path), path.stem)
    # The name of a new experiment is its default folder, recordings/NAME: one path component,
    # so that it can neither point elsewhere nor be recordings/ itself (which --force would
    # empty). Checked here, not in Experiment: a recording made before keeps its name.
    name = experiment.name
    if name in ("", ".", "..") or "/" in name or "\0" in name:
        raise ConfigError(f"the name in {path} must be a plain folder name, got {name!r}")
    return experiment


def load_preset(name: str) -> Experiment:
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r} (known: {', '.join(PRESETS)})")
    text = resources.files("pipeline").joinpath("presets", f"{name}.toml").read_text()
    return experiment_from_dict(tomllib.loads(text), f"preset {name}", name)
