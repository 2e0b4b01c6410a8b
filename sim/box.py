"""The box (flat base and two side walls, of infinite mass) and its prescribed height y(t).

At rest the box spans 0 <= x <= box_width with its base at y = 0 (DESIGN.md Sec. 2). During a
tap the whole box moves as y(t) = A sin(w (t - t0)) for half a period, then stops at y = 0.
"""
import math
import numbers
from dataclasses import dataclass

import numpy as np
from sim.jit import helper

REST = 0.0
SINE = 1.0
KIND, AMPLITUDE, OMEGA, START = range(4)


@helper
def box_is_moving(motion, t):
    """True while a tap is under way: the half period after its start (the settle count waits
    for the box to stop)."""
    return motion[KIND] == SINE and 0.0 <= t - motion[START] <= math.pi / motion[OMEGA]


@helper
def box_height(motion, t):
    """Height and vertical velocity of the box at time t (the paper's tap, Sec. IV)."""
    if box_is_moving(motion, t):
        tau = t - motion[START]
        w = motion[OMEGA]
        return motion[AMPLITUDE] * math.sin(w * tau), motion[AMPLITUDE] * w * math.cos(w * tau)
    return 0.0, 0.0


@dataclass(frozen=True)
class SineTap:
    """y(t) = A sin(w (t - t_start)) for half a period; peak acceleration Gamma = A w^2 (in g)."""

    amplitude: float
    t_start: float
    omega: float = 2.0

    def __post_init__(self):
        _check_omega(self.omega)
        for name in ("amplitude", "t_start"):  # the kernel reads them as float64, unchecked
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
                raise ValueError(f"a tap's {name} must be a finite number, got {value!r}")

    @classmethod
    def from_gamma(cls, gamma: float, t_start: float, omega: float = 2.0) -> "SineTap":
        _check_omega(omega)  # before it divides
        try:
            amplitude = gamma / omega**2
        except (ZeroDivisionError, OverflowError):  # omega**2 under- or overflows
            raise ValueError(f"a tap's angular frequency {omega!r} is too far from the paper's 2") from None
        return cls(amplitude=amplitude, t_start=t_start, omega=omega)

    @property
    def t_end(self) -> float:
        return self.t_start + math.pi / self.omega

    def array(self) -> np.ndarray:
        return np.array([SINE, self.amplitude, self.omega, self.t_start])


AT_REST = np.array([REST, 0.0, 1.0, 0.0])


def _check_omega(omega: float) -> None:
    # The kernel divides by omega (the half period), and without a test for zero (sim.jit): a
    # zero would give a tap that never ends.
    if isinstance(omega, bool) or not isinstance(omega, numbers.Real) or not (math.isfinite(omega) and omega > 0.0):
        raise ValueError(f"a tap's angular frequency must be a positive number, got {omega!r}")


def motion_array(values) -> np.ndarray:
    """A box motion as the kernel reads it (SineTap.array, AT_REST), from a checkpoint: checked."""
    motion = np.array(values, dtype=np.float64)
    if motion.shape != AT_REST.shape or not np.all(np.isfinite(motion)) or motion[KIND] not in (REST, SINE):
        raise ValueError(f"a box motion is {len(AT_REST)} finite numbers of kind {REST:g} or {SINE:g}")
    _check_omega(float(motion[OMEGA]))
    return motion
