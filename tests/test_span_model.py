"""The span model against values derived independently (exact integrals, quadrature)."""
import math

import numpy as np
import pytest

from tracker.span_model import MAX_TURN, sample_spans, span_density


def test_two_disk_arch_matches_the_exact_law():
    rng = np.random.default_rng(1)
    x = sample_spans(2, 400_000, rng)
    # Mean 2/pi; the standard error of 4e5 draws of cos(theta) (variance 1/2 - 4/pi^2) is 5e-4.
    assert x.mean() == pytest.approx(2 / math.pi, abs=3e-3)
    # Distribution: P(X <= a) = 1 - (2/pi) arccos(a) for the density 2 / (pi sqrt(1 - x^2)).
    for a in (0.2, 0.5, 0.9):
        assert np.mean(x <= a) == pytest.approx(1 - 2 / math.pi * math.acos(a), abs=4e-3)


def test_three_disk_arch_mean_matches_quadrature():
    # E[cos t1 + cos t2] over t1 > t2, t1 - t2 <= 2 pi/3, both uniform on (-pi/2, pi/2),
    # by a midpoint rule on a fine grid: independent of the sampler.
    m = 1500
    t = -math.pi / 2 + (np.arange(m) + 0.5) * math.pi / m
    t1, t2 = np.meshgrid(t, t, indexing="ij")
    allowed = (t1 > t2) & (t1 - t2 <= MAX_TURN)
    expected = float(np.sum((np.cos(t1) + np.cos(t2)) * allowed) / np.sum(allowed))
    x = sample_spans(3, 400_000, np.random.default_rng(2))
    assert x.mean() == pytest.approx(expected, abs=4e-3)  # standard error about 1e-3
    assert 0 < x.min() and x.max() <= 2.0


def test_density_is_normalised_and_spans_grow_with_s():
    bins = np.linspace(0, 4, 81)
    for s in (2, 3, 4):
        assert np.sum(span_density(s, bins, samples=50_000) * np.diff(bins)) == pytest.approx(1.0)
    means = [sample_spans(s, 50_000, np.random.default_rng(s)).mean() for s in (2, 3, 4, 5)]
    assert means == sorted(means)
    with pytest.raises(ValueError):
        sample_spans(1, 10, np.random.default_rng(0))
