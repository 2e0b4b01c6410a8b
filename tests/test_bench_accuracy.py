"""The accuracy benchmark's test of a row against the reference, on numbers whose answer is known."""
import numpy as np

from pipeline.bench_accuracy import _differs, _interval


def test_a_paired_shift_is_found_and_noise_is_not():
    rng = np.random.default_rng(0)
    reference = rng.normal(3.3, 0.05, 8)  # beds differ from each other far more than...
    noise = rng.normal(0.0, 0.002, 8)  # ... one bed at two dt: the pairing removes the former
    assert _differs(reference + 0.01 + noise, reference)  # 14 times the standard error of the noise
    assert not _differs(reference, reference)
    steps = np.arange(8.0)  # exact in binary: the same shift on every bed, no rounding spread
    assert _differs(steps + 0.5, steps) and not _differs(steps, steps)
    # The benchmark's other mark misses that shift: the shifted mean lies inside the reference's
    # own 95% interval, whose half-width is set by the spread between beds.
    mean, half_width = _interval(reference)
    assert abs(np.mean(reference + 0.01 + noise) - mean) <= half_width


def test_the_paired_test_raises_false_alarms_at_its_level():
    # With no true difference the test must flag about 5% of samples: over 4000 seeded draws the
    # rate's standard error is 0.34%, so 3.5-6.5% allows 4.4 of them either way.
    rng = np.random.default_rng(1)
    alarms = sum(_differs(rng.normal(0.0, 1.0, 8), np.zeros(8)) for _ in range(4000))
    assert 0.035 < alarms / 4000 < 0.065
