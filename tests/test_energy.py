"""Without damping and friction, velocity Verlet conserves energy to O(dt^2)."""
import numpy as np

from pipeline.accuracy import energy_error


def test_energy_error_scales_with_dt_squared():
    dts = np.array([2e-4, 1e-4, 5e-5, 2.5e-5])
    # Each collision adds an error whose size depends on where in a step the contact starts
    # and ends, so one run's error is noisy; the mean over six beds is not.
    errors = np.array([np.mean([energy_error(dt, seed) for seed in range(6)]) for dt in dts])
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    # Second order means slope 2; the spread of six beds moves the fit by about 0.2.
    assert 1.6 < slope < 2.4, (slope, errors)
    # Bounded: at the paper's dt, 40 disks bouncing for 2 time units keep energy to 1e-4.
    assert errors[1] < 1e-4
