"""The restricted random walk model of an arch's horizontal span (To, Lai & Pak, PRL 86, 71, 2001).

Our reading of the model, as used for the paper's Fig. 6: an arch of s disks is a walk of
s - 1 links of length d from its left end to its right end. Link k makes an angle theta_k with
the horizontal, each uniform in (-pi/2, pi/2), restricted so that
- the arch is convex, every inner disk resting on its two neighbours: theta_1 > ... > theta_{s-1};
- disks next but one do not overlap: the walk turns by at most 2 pi / 3 at each disk,
  theta_k - theta_{k+1} <= 2 pi / 3.
The span is X = d sum_k cos(theta_k). For s = 2 there is no restriction and X = d cos(theta):
density 2 / (pi sqrt(d^2 - X^2)) on (0, d), mean 2 d / pi.
"""
from __future__ import annotations

import math

import numpy as np

MAX_TURN = 2.0 * math.pi / 3.0


def sample_spans(s: int, n: int, rng: np.random.Generator, diameter: float = 1.0) -> np.ndarray:
    """n spans of s-disk arches drawn from the model (rejection sampling, exact)."""
    if s < 2:
        raise ValueError("an arch has at least two disks")
    out = np.empty(0)
    while len(out) < n:
        batch = max(1024, 2 * (n - len(out)))
        theta = np.sort(rng.uniform(-math.pi / 2, math.pi / 2, size=(batch, s - 1)), axis=1)[:, ::-1]
        # Sorting i.i.d. angles gives exactly the uniform law conditioned on the order.
        ok = np.all(theta[:, :-1] - theta[:, 1:] <= MAX_TURN, axis=1) if s > 2 else np.ones(batch, bool)
        out = np.concatenate([out, diameter * np.cos(theta[ok]).sum(axis=1)])
    return out[:n]


def span_density(s: int, bins: np.ndarray, samples: int = 200_000, seed: int = 0, diameter: float = 1.0) -> np.ndarray:
    """The model's span density on the given bin edges (a histogram of `samples` draws)."""
    spans = sample_spans(s, samples, np.random.default_rng(seed), diameter)
    density, _ = np.histogram(spans, bins=bins, density=True)
    return density
