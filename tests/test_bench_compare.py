"""arches bench --compare: two checkouts side by side."""
from pathlib import Path

from pipeline.bench_compare import compare


def test_a_checkout_against_itself_runs_the_same_trajectory_at_a_finite_ratio():
    # The falling scene only (the dense ones deposit a bed first, ~10 s per process): two
    # processes of one checkout must end bitwise alike, which is what the digest column reports.
    root = Path(__file__).parent.parent
    (result,) = compare(root, quick=True, modes=("falling, supports + events",))
    assert result["same"]
    assert result["this_us"] > 0 and result["other_us"] > 0 and 0.2 < result["ratio"] < 5.0
