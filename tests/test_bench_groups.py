"""The quick benchmark groups run to the end: a group that breaks (features did, once a scene
without rotation began refusing spins) would otherwise only show at the next `make bench`."""
import subprocess
import sys


def test_sim_and_features_groups_run_quick():
    out = subprocess.run([sys.executable, "-m", "pipeline.cli", "bench", "--only", "sim", "features", "--quick"],
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    # Every skin runs the same trajectory: the sim group says so per workload.
    assert out.stdout.count("every skin ends bitwise at the same positions") == 3, out.stdout
    for row in ("| 1e-06 (cell list every step) |", "| 0.2 |", "| no rotation |", "| no friction (mu = 0) |",
                "| nothing (no friction, rotation, supports, events) |", "Frames (CPU time"):
        assert row in out.stdout, row
