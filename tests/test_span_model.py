"""The span model against values derived independently (exact integrals, quadrature)."""
import math

import numpy as np
import pytest

from tracker.span_model import sample_spans, span_density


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
    allowed = (t1 > t2) & (t1 - t2 <= 2 * math.pi / 3)  # the paper's restriction, written out
    expected = float(np.sum((np.cos(t1) + np.cos(t2)) * allowed) / np.sum(allowed))
    x = sample_spans(3, 400_000, np.random.default_rng(2))
    assert x.mean() == pytest.approx(expected, abs=4e-3)  # standard error about 1e-3
    assert 0 < x.min() and x.max() <= 2.0


def test_density_follows_the_exact_two_disk_law_and_spans_grow_with_s():
    # s = 2: the bin averages of 2 / (pi sqrt(1 - x^2)), from its integral (2/pi) arcsin(x).
    # 400,000 draws put about 1e4 in each of 20 bins: 1% relative noise, 3% allowed; the last
    # bin, where the density diverges, is left out of the relative test.
    bins = np.linspace(0, 1, 21)
    exact = np.diff(2 / math.pi * np.arcsin(bins)) / np.diff(bins)
    density = span_density(2, bins, samples=400_000)
    assert density[:-1] == pytest.approx(exact[:-1], rel=3e-2)
    means = [sample_spans(s, 50_000, np.random.default_rng(s)).mean() for s in (2, 3, 4, 5)]
    assert means == sorted(means)
    with pytest.raises(ValueError):
        sample_spans(1, 10, np.random.default_rng(0))
