"""The accuracy benchmark's test of a row against the reference, on numbers whose answer is known."""
import numpy as np

from pipeline.bench_accuracy import _differs


def test_a_paired_shift_is_found_and_noise_is_not():
    rng = np.random.default_rng(0)
    reference = rng.normal(3.3, 0.05, 8)  # beds differ from each other far more than...
    noise = rng.normal(0.0, 0.002, 8)  # ... one bed at two dt: the pairing removes the former
    assert _differs(reference + 0.01 + noise, reference)  # 14 times the standard error of the noise
    assert not _differs(reference + noise - noise.mean(), reference)  # mean difference exactly zero
    assert not _differs(reference, reference)
    assert _differs(reference + 0.01, reference)  # the same shift on every bed
    # An unpaired comparison of the means would miss that shift: it is a fifth of the beds' spread.
    assert abs(0.01) < 2.365 * reference.std(ddof=1) / np.sqrt(8)
