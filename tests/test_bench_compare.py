"""arches bench --compare: two checkouts side by side."""
import os
from pathlib import Path

import pytest

from conftest import alive, child_processes
from pipeline.bench_compare import MODES, CompareError, compare


def test_a_checkout_against_itself_runs_the_same_trajectory_at_a_finite_ratio():
    # The falling scene only (the dense ones deposit a bed first, ~10 s per process): two
    # processes of one checkout must end bitwise alike, which is what the digest column reports.
    root = Path(__file__).parent.parent
    (result,) = compare(root, quick=True, modes=[m for m in MODES if m[1] == "falling"], report=lambda line: None)
    assert result["same"]
    assert result["this_us"] > 0 and result["other_us"] > 0 and result["ratio"] > 0  # timings: no bounds


def test_a_checkout_that_cannot_run_is_one_error_and_leaves_no_process(tmp_path):
    (tmp_path / "sim").mkdir()
    (tmp_path / "sim" / "simulation.py").write_text("raise ImportError('broken on purpose')\n")
    with pytest.raises(CompareError, match="stopped"):
        compare(tmp_path, quick=True, modes=[m for m in MODES if m[1] == "falling"], report=lambda line: None)
    assert not [pid for pid in child_processes(os.getpid()) if alive(pid)]  # this checkout's worker too
